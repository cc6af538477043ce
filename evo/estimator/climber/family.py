"""The thesis's estimator as a family (thesis: "Algorithm implementation"; SPEC §5): the
causal coordinate hill climber over weighted error terms. Its config is
:mod:`evo.estimator.climber.config`, its search space and codec :mod:`evo.estimator.climber.space`, its
estimator :mod:`evo.estimator.climber.estimator` (compiled kernel :mod:`evo.estimator.climber.kernel`)."""

from __future__ import annotations

from evo.estimator.climber.config import ClimberEstimatorConfig, from_dict, to_dict
from evo.estimator.climber.estimator import Estimator
from evo.estimator.family import Family
from evo.estimator.climber.space import DEFAULT_SPACE, GYRO_SPACE, ClimberSpace

FAMILY = Family(name="climber", config_type=ClimberEstimatorConfig, load=from_dict, dump=to_dict,
                make=lambda config, geometry: Estimator(config, geometry),
                space_from_dict=ClimberSpace.from_dict, default_space=lambda: DEFAULT_SPACE, gyro_space=lambda: GYRO_SPACE,
                summary="the thesis's causal hill climber over weighted error terms")
