"""Helpers shared by the kalman tests (tests/ is on the path: conftest)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from evo.estimator.kalman import KalmanConfig, KalmanEstimator


def left_and_mirrored_right(config: KalmanConfig, scenario, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """The estimates of a scenario's first frames on its (left) arm, and of the same readings
    mirrored in y on a right arm: a right arm's filter must be the mirrored left arm's."""
    t, obs = scenario.frames.t[:frames], scenario.frames.observed[:frames]
    mirrored = obs.copy()
    mirrored[..., 1] *= -1.0
    left = KalmanEstimator(config, scenario.geometry).run(t, obs)
    right = KalmanEstimator(config, replace(scenario.geometry, side="right")).run(t, mirrored)
    return left, right
