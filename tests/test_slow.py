"""Slow checks (``python -m pytest -m slow``; CI runs them): the kernel against the
reference on longer streams, for the evolved configurations committed in ``runs/`` (of
either family)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evo.estimator import Estimator, load_config
from evo.estimator.kalman import KalmanConfig, KalmanEstimator
from evo.estimator.kalman import reference as kalman_reference
from evo.fitness.scenario import GyroSpec, NoiseSpec, ScenarioSpec, simulate

ROOT = Path(__file__).resolve().parents[1]
EXPORTS = sorted((ROOT / "runs").glob("*/best_export.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("path", EXPORTS, ids=[p.parent.name for p in EXPORTS])
def test_kernel_equals_reference_for_evolved_configs(path):
    config = load_config(path)
    # with gyros and a calibration lead-in, so the gyro runs' exports (which need them) are checked too;
    # an export without a gyro term ignores the rates
    sc = simulate(ScenarioSpec(seed=77, regime="all", duration=12.0, jitter=0.1, calibration=1.0,
                               noise=NoiseSpec(idle_noise=1.0, zero_offset=2.0, mount_tilt=0.03),
                               gyro=GyroSpec(zero_offset=2.0, noise=0.5, drift=0.05)))
    t, obs, gyro = sc.frames.t, sc.frames.observed, sc.frames.gyro
    if isinstance(config, KalmanConfig):
        # the filter is chaotic over long streams: compiled and plain agree to rounding at the
        # start. The reference is one filter: a bank's is the filter each of its hypotheses runs,
        # on the readings the units' fits have corrected (the fits: tests/test_kalman_selfcal.py).
        config = replace(config, hypotheses=1, fit_offsets=False, fit_axes=False)
        fast = KalmanEstimator(config, sc.geometry).run(t[:60], obs[:60], gyro[:60])
        ref = kalman_reference.estimate(t[:60], obs[:60], config, sc.geometry, gyro[:60])
        # rounding for 30 frames; then the chaos may grow it (kalman-fit-slow: 5e-9 at frame
        # 30, 1e-7 at 40, 2e-6 at 60)
        assert np.abs(fast - ref)[:30].max() <= 1e-7
        assert np.abs(fast - ref).max() <= 1e-5
        return
    fast = Estimator(config, sc.geometry).run(t, obs, gyro)
    ref = Estimator(config, sc.geometry, backend="reference").run(t, obs, gyro)
    assert np.abs(fast - ref).max() <= 1e-6


def test_there_are_evolved_configs_to_check():
    assert len(EXPORTS) >= 4
