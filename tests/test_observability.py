"""bench/studies/observability.py (issue 11): what the readings can tell without an estimator.

Beyond the heading (tests/test_aligned.py), a pose can have a *static twin*: another pose
inside the joint limits with the same three gravity directions and other end points; and the
oracle's floor is exactly zero on exact readings (so its dynamic part is subtracted right)
and not on readings with unit offsets."""

from __future__ import annotations

import dataclasses

import numpy as np

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.fitness.aligned import aligned_frame_errors
from evo.fitness.scenario import NoiseSpec, ScenarioSpec

from bench_scripts import load_bench


def load_observability():
    return load_bench("studies/observability")


def test_a_pose_has_a_static_twin_with_the_same_gravity_and_other_end_points():
    obs = load_observability()
    pose = np.array([-0.8, 1.0, 0.3, 1.2, 0.4, 0.3, 0.2])
    twins = obs.static_twins(pose, DEFAULT_GEOMETRY, 20, np.random.default_rng(0))
    assert len(twins) >= 2
    g = obs.gravity(pose[None], DEFAULT_GEOMETRY)[0]
    lo, hi = np.array(DEFAULT_GEOMETRY.limits.lower), np.array(DEFAULT_GEOMETRY.limits.upper)
    for twin in twins:
        np.testing.assert_allclose(obs.gravity(twin[None], DEFAULT_GEOMETRY)[0], g, atol=1e-5)
        assert np.all(twin >= lo - 1e-12) and np.all(twin <= hi + 1e-12)
    d, _ = aligned_frame_errors(np.repeat(pose[None], len(twins), 0), twins, DEFAULT_GEOMETRY)
    assert d.mean(axis=1).max() > 0.1  # not the truth turned about the vertical: another pose
    assert obs.twin_distances(pose[None], DEFAULT_GEOMETRY, 20, np.random.default_rng(0))[0] > 0.1


def test_the_oracle_floor_is_zero_on_exact_readings_and_not_with_unit_offsets():
    obs = load_observability()
    spec = ScenarioSpec(seed=5, regime="slow", duration=3.0, noise=NoiseSpec(quantise=False))
    exact = obs.oracle_errors(spec.simulate(), step=10)
    assert len(exact) == len(range(0, round(3.0 / 0.03) + 1, 10)) and exact.max() < 1e-6
    offsets = obs.oracle_errors(dataclasses.replace(spec, noise=NoiseSpec(quantise=False, zero_offset=2.0)).simulate(), 10)
    assert offsets.mean() > 1e-3
