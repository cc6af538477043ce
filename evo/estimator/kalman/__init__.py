"""The ``kalman`` estimator family: an iterated extended Kalman filter on the angles and
their derivatives with the simulator's exact sensor model (thesis: "Future work"; issue 11)."""

from evo.estimator.kalman.config import (
    FAMILY, KALMAN_GENES, KalmanConfig, dumps_kalman_config, load_kalman_config, save_kalman_config,
)
from evo.estimator.kalman.estimator import KalmanEstimator

__all__ = ["FAMILY", "KALMAN_GENES", "KalmanConfig", "KalmanEstimator", "dumps_kalman_config",
           "load_kalman_config", "save_kalman_config"]
