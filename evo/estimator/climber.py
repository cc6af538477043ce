"""The thesis's estimator as a family (thesis: "Algorithm implementation"; SPEC §5): the
causal coordinate hill climber over weighted error terms. Its config is
:mod:`evo.estimator.config`, its search space and codec :mod:`evo.estimator.space`, its
estimator :mod:`evo.estimator.estimator` (compiled kernel :mod:`evo.estimator.kernel`)."""

from __future__ import annotations

from evo.estimator.config import EstimatorConfig, from_dict, to_dict
from evo.estimator.estimator import Estimator
from evo.estimator.family import Family
from evo.estimator.space import DEFAULT_SPACE, GYRO_SPACE, ClimberSpace

FAMILY = Family(name="climber", config_type=EstimatorConfig, load=from_dict, dump=to_dict,
                make=lambda config, geometry: Estimator(config, geometry),
                space_from_dict=ClimberSpace.from_dict, default_space=lambda: DEFAULT_SPACE, gyro_space=lambda: GYRO_SPACE,
                summary="the thesis's causal hill climber over weighted error terms")
