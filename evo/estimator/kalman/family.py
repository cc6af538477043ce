"""The kalman family's record for the registry (docs/search.md "Adding an estimator family")."""

from __future__ import annotations

from evo.estimator.family import Family
from evo.estimator.kalman.config import FAMILY as NAME, KalmanConfig
from evo.estimator.kalman.estimator import KalmanEstimator
from evo.estimator.kalman.space import KalmanSpace, default_space

FAMILY = Family(name=NAME, config_type=KalmanConfig, load=KalmanConfig.from_dict, dump=KalmanConfig.to_dict,
                make=lambda config, geometry: KalmanEstimator(config, geometry),
                space_from_dict=KalmanSpace.from_dict, default_space=default_space,
                gyro_space=lambda: default_space(gyro=True),
                summary="an iterated extended Kalman filter on angles, rates and accelerations")
