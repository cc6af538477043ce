"""Simulator: motions, exact accelerations, WiiMote readings, determinism (SPEC §3–4)."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from evo.arm import ArmGeometry, forward_kinematics, quantise, dequantise
from evo.arm.kinematics import sensor_jets
from evo.errors import ScenarioError
from evo.fitness.motion import evaluate_plan, hermite, plan_movements
from evo.fitness.scenario import REGIMES, NoiseSpec, ScenarioSpec, sense, simulate


def test_hermite_meets_its_listed_properties():
    u = np.linspace(0, 1, 101)
    h, h1, h2 = hermite(u)
    assert h[0] == 0 and h[-1] == 1 and h1[0] == 0 and h1[-1] == 0
    np.testing.assert_allclose(1 - h, hermite(1 - u)[0], atol=1e-15)  # 1 - h(t) = h(1 - t)
    np.testing.assert_allclose(np.gradient(h, u)[1:-1], h1[1:-1], atol=1e-3)
    np.testing.assert_allclose(np.gradient(h1, u)[1:-1], h2[1:-1], atol=1e-9)


def test_accelerations_match_a_fine_central_difference_of_positions():
    geom = ArmGeometry()
    plan = plan_movements(np.random.default_rng(3), geom.limits, 20.0, REGIMES["fast"])
    t = np.linspace(0.05, 19.9, 400)
    # stay clear of movement boundaries, where the angular acceleration jumps
    edges = np.concatenate([plan.starts, plan.starts + plan.durations])
    t = t[np.min(np.abs(t[:, None] - edges[None, :]), axis=1) > 1e-3]
    a, da, dda = (x.T for x in evaluate_plan(plan, t))
    _, vel, acc = sensor_jets(a, da, dda, geom)
    h = 1e-5  # truncation ~h², rounding ~eps/h²: both well under 1e-6 of the scale here
    pos = lambda tt: forward_kinematics(evaluate_plan(plan, tt)[0].T, geom).sensors
    fd_acc = (pos(t + h) - 2 * pos(t) + pos(t - h)) / h**2
    fd_vel = (pos(t + h) - pos(t - h)) / (2 * h)
    scale = np.abs(acc).max()
    assert scale > 5.0  # fast movements really accelerate
    assert np.abs(fd_acc - acc).max() / scale < 1e-6
    assert np.abs(fd_vel - vel).max() / np.abs(vel).max() < 1e-6


def test_sensor_at_rest_reads_one_g_and_32_counts():
    n = 5
    a = np.zeros((n, 7))
    z = np.zeros((n, 7))
    rng = np.random.default_rng(0)
    frames = sense(np.arange(n) * 0.03, a, z, z, ArmGeometry(), NoiseSpec(), rng, rng)
    np.testing.assert_allclose(np.linalg.norm(frames.readings, axis=2), 9.81)
    np.testing.assert_array_equal(frames.counts[0], [[128, 128, 160]] * 3)
    # a pose hanging down, rotated: still 1 g
    b = np.tile([-1.0, 1.2, 0.3, 1.0, 0.4, -0.3, 0.2], (n, 1))
    f2 = sense(np.arange(n) * 0.03, b, z, z, ArmGeometry(), NoiseSpec(), rng, rng)
    np.testing.assert_allclose(np.linalg.norm(f2.readings, axis=2), 9.81)


def test_quantisation_is_the_thesis_formula():
    s = np.array([0.0, 9.81, -9.81, 4 * 9.81, -5 * 9.81, 0.1535])
    np.testing.assert_array_equal(quantise(s), [128, 160, 96, 255, 0, 129])
    assert dequantise(np.array([160]))[0] == pytest.approx(9.81)


def test_same_spec_same_bits_in_another_process():
    spec = ScenarioSpec(seed=11, regime="fast", duration=5.0, jitter=0.2,
                        noise=NoiseSpec(idle_noise=1.0, zero_offset=2.0, mount_shift=0.01, mount_tilt=0.05))
    f = simulate(spec).frames

    def digest(fr) -> str:
        hsh = hashlib.sha256()
        for arr in (fr.t, fr.angles, fr.rates, fr.accels, fr.readings, fr.counts, fr.observed):
            hsh.update(np.ascontiguousarray(arr).tobytes())
        return hsh.hexdigest()

    code = (
        "from evo.fitness.scenario import *; import hashlib, numpy as np\n"
        f"spec = {spec!r}\n"
        "f = simulate(spec).frames; h = hashlib.sha256()\n"
        "for a in (f.t, f.angles, f.rates, f.accels, f.readings, f.counts, f.observed): h.update(np.ascontiguousarray(a).tobytes())\n"
        "print(h.hexdigest())\n"
    )
    code = code.replace("ArmGeometry(", "__import__('evo.arm.geometry', fromlist=['x']).ArmGeometry(")
    code = code.replace("JointLimits(", "__import__('evo.arm.geometry', fromlist=['x']).JointLimits(")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == digest(f)
    assert digest(simulate(replace(spec, seed=12)).frames) != digest(f)


@pytest.mark.parametrize("regime", list(REGIMES))
def test_regimes_draw_movement_times_in_their_range(regime):
    lo, hi = REGIMES[regime]
    plan = plan_movements(np.random.default_rng(1), ArmGeometry().limits, 60.0, (lo, hi))
    assert plan.durations.min() >= lo and plan.durations.max() <= hi
    assert plan.starts[-1] + plan.durations[-1] >= 60.0


def test_fixed_movement_time_and_joint_limits():
    sc = simulate(ScenarioSpec(seed=2, movement_time=0.75, duration=30.0))
    limits = sc.spec.geometry.limits
    assert np.all(sc.frames.angles >= np.array(limits.lower) - 1e-12)
    assert np.all(sc.frames.angles <= np.array(limits.upper) + 1e-12)
    assert sc.spec.group == "T0.75"


def test_velocity_is_continuous_across_movements():
    plan = plan_movements(np.random.default_rng(4), ArmGeometry().limits, 20.0, REGIMES["fast"])
    inner = plan.starts[1:-1]
    before = evaluate_plan(plan, inner - 1e-9)[1]
    after = evaluate_plan(plan, inner + 1e-9)[1]
    assert np.abs(before).max() < 1e-6 and np.abs(after).max() < 1e-6  # at rest at every joint
    mid = evaluate_plan(plan, inner + plan.durations[1:-1] / 2)[1]
    assert np.abs(mid).max() > 1.0  # ... and moving in between


def test_jitter_keeps_times_increasing_and_bounded():
    sc = simulate(ScenarioSpec(seed=5, duration=10.0, jitter=0.45))
    t = sc.frames.t
    assert np.all(np.diff(t) > 0)
    assert np.abs(t - np.arange(len(t)) * 0.03).max() <= 0.45 * 0.03 + 1e-12


def test_noise_sources_leave_the_motion_alone():
    base = simulate(ScenarioSpec(seed=9, duration=5.0))
    noisy = simulate(ScenarioSpec(seed=9, duration=5.0, noise=NoiseSpec(idle_noise=1.5, zero_offset=2.0)))
    np.testing.assert_array_equal(base.frames.angles, noisy.frames.angles)
    np.testing.assert_array_equal(base.frames.readings, noisy.frames.readings)
    assert np.mean(base.frames.counts != noisy.frames.counts) > 0.3


def test_mount_misplacement_changes_readings_not_the_nominal_arm():
    a = simulate(ScenarioSpec(seed=9, duration=5.0))
    b = simulate(ScenarioSpec(seed=9, duration=5.0, noise=NoiseSpec(mount_shift=0.02, mount_tilt=0.1)))
    assert np.abs(a.frames.readings - b.frames.readings).max() > 0.1
    assert a.geometry == b.geometry  # the estimator is given the nominal arm


def test_unquantised_readings_are_exact():
    sc = simulate(ScenarioSpec(seed=1, duration=3.0, noise=NoiseSpec(quantise=False)))
    np.testing.assert_array_equal(sc.frames.observed, sc.frames.readings)


def test_specs_are_frozen_hashable_and_validated():
    spec = ScenarioSpec(seed=1)
    assert hash(spec) == hash(ScenarioSpec(seed=1))
    with pytest.raises(Exception):
        spec.seed = 2  # type: ignore[misc]
    for bad in (dict(regime="warp"), dict(duration=-1.0), dict(dt=0.0), dict(jitter=0.5), dict(seed=-1),
                dict(movement_time=0.0)):
        with pytest.raises(ScenarioError):
            ScenarioSpec(**bad)
    with pytest.raises(ScenarioError, match="idle_noise"):
        NoiseSpec(idle_noise=-1.0)
