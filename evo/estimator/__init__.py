"""The causal pose estimators and their families (thesis: "Algorithm implementation"; SPEC §5).

:mod:`.family` is the protocol, :mod:`.registry` the families by name and the shared paths
(config files, :func:`estimate`); the families: :mod:`.climber` the thesis's estimator (config,
space and codec, kernel, reference, hand-set configurations), :mod:`.kalman` the Kalman filter,
:mod:`.baselines` the two baselines.
"""

from evo.estimator.baselines import BASELINES, BaselineConfig
from evo.estimator.climber import (
    TERMS, ClimberConfig, ClimberEstimatorConfig, Estimator, TermConfig, from_dict, gravity_only, to_dict,
)
from evo.estimator.registry import (
    FAMILIES, config_from_dict, config_to_dict, dumps_config, estimate, family_of, get_family, load_config,
    load_space, make_estimator, register_family, save_config, save_space,
)

__all__ = [
    "BASELINES", "BaselineConfig", "TERMS", "ClimberConfig", "ClimberEstimatorConfig", "TermConfig", "from_dict",
    "to_dict", "Estimator", "gravity_only", "FAMILIES", "config_from_dict", "config_to_dict", "dumps_config",
    "estimate", "family_of", "get_family", "load_config", "load_space", "make_estimator", "register_family",
    "save_config", "save_space",
]
