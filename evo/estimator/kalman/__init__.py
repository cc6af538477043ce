"""The ``kalman`` estimator family: an iterated extended Kalman filter on the angles and
their derivatives with the simulator's exact sensor model (thesis: "Future work"; issue 11),
optionally with the MotionPlus rates as measurements (issue 13)."""

from evo.estimator.kalman.config import (
    FAMILY, KALMAN_GENES, KALMAN_GENES_WITH_GYRO, KalmanConfig, dumps_kalman_config, gyro_config,
    load_kalman_config, save_kalman_config,
)
from evo.estimator.kalman.estimator import KalmanEstimator

__all__ = ["FAMILY", "KALMAN_GENES", "KALMAN_GENES_WITH_GYRO", "KalmanConfig", "KalmanEstimator",
           "dumps_kalman_config", "gyro_config", "load_kalman_config", "save_kalman_config"]
