"""Shared fixtures."""

from __future__ import annotations

import numpy as np
import pytest

from evo.fitness.scenario import NoiseSpec, ScenarioSpec, simulate


@pytest.fixture(scope="session")
def short_scenario():
    """A quantised, slightly noisy 6-second scenario (200 frames)."""
    return simulate(ScenarioSpec(seed=7, regime="medium", duration=6.0, noise=NoiseSpec(idle_noise=0.7)))


@pytest.fixture()
def rng():
    return np.random.default_rng(12345)
