"""The ``climber`` estimator family, the thesis's estimator (thesis: "Algorithm implementation",
"Combining the error functions", "Finding optimal algorithm settings"; SPEC §5–6): the causal
coordinate hill climber over weighted error terms.

:mod:`.config` is its configuration (:class:`ClimberEstimatorConfig`; :class:`ClimberConfig` is
the climbing settings inside it), :mod:`.space` its search space and codec, :mod:`.estimator`
the estimator users call, :mod:`.reference` the estimator as the thesis writes it and
:mod:`.kernel` its compiled equal, both reading :mod:`.model`; :mod:`.handset` the thesis's
hand-set configurations; :mod:`.family` the :class:`~evo.estimator.family.Family` record.
"""

from evo.estimator.climber.config import TERMS, ClimberConfig, ClimberEstimatorConfig, TermConfig, from_dict, to_dict
from evo.estimator.climber.estimator import Estimator, gravity_only
from evo.estimator.climber.family import FAMILY
from evo.estimator.climber.handset import HANDSET
from evo.estimator.climber.space import DEFAULT_SPACE, GYRO_SPACE, ClimberSpace

__all__ = ["DEFAULT_SPACE", "FAMILY", "GYRO_SPACE", "HANDSET", "TERMS", "ClimberConfig", "ClimberEstimatorConfig",
           "ClimberSpace", "Estimator", "TermConfig", "from_dict", "gravity_only", "to_dict"]
