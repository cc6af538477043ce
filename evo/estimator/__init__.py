"""The causal pose estimator (thesis: "Algorithm implementation"; SPEC §5)."""

from evo.estimator.config import (
    TERMS, ClimberConfig, EstimatorConfig, TermConfig, dumps_config, from_dict, load_config,
    save_config, to_dict,
)
from evo.estimator.estimator import BASELINES, Estimator, estimate_baseline, gravity_only

__all__ = [
    "TERMS", "ClimberConfig", "EstimatorConfig", "TermConfig", "dumps_config", "from_dict",
    "load_config", "save_config", "to_dict", "BASELINES", "Estimator", "estimate_baseline",
    "gravity_only",
]
