"""The units' fits while the filter runs (evo.estimator.kalman.selfcal; issue 11): the sphere
fit finds a unit's zero offsets, the hinge fit finds where the upper-arm and forearm units see
the elbow's axis, both are causal and stream to the bits of a batch, a railed unit is left
alone, a diverged filter cannot drive them away, and the keys are validated and written only
when used. What they buy on the held-out sets is measured in docs/model.md "Fitting the units
while running"; here one simulated slow stream shows the direction."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.arm.kinematics import _tilt, sensor_readings
from evo.arm.sensor import G
from evo.errors import ConfigError
from evo.estimator.kalman import KalmanConfig, KalmanEstimator, dumps_kalman_config, load_kalman_config
from evo.estimator.kalman import selfcal
from evo.estimator.kalman.config import FIT_KEYS, KALMAN_FIT_GENES
from evo.estimator.kalman.estimator import SAT_HIGH, SAT_LOW
from evo.fitness.aligned import aligned_error_sums
from evo.fitness.scenario import NoiseSpec, ScenarioSpec, misplace, streams
from kalman_helpers import left_and_mirrored_right  # tests/ is on the path (conftest)

FITS = replace(KalmanConfig(), fit_offsets=True, fit_axes=True)
LOWER, UPPER = np.array(DEFAULT_GEOMETRY.limits.lower), np.array(DEFAULT_GEOMETRY.limits.upper)
HELDOUT_LIKE = NoiseSpec(idle_noise=1.0, zero_offset=2.0, mount_shift=0.01, mount_tilt=0.03)


def static_readings(geometry, n: int, seed: int) -> np.ndarray:
    """Readings (n, 3, 3) of random poses at rest, through the simulator's own sensor model."""
    a = LOWER + (UPPER - LOWER) * np.random.default_rng(seed).random((n, 7))
    z = np.zeros_like(a)
    return sensor_readings(a, z, z, geometry)


def observe_all(frames: np.ndarray, offsets: bool, axes: bool, offset_prior: float = 0.7,
                axis_prior: float = 0.9, dyn: np.ndarray | None = None, dt: float = 0.03,
                offset_dynamics: float = 0.0) -> dict[str, np.ndarray]:
    f = selfcal.new_state()
    d = np.zeros((3, 3)) if dyn is None else dyn
    for raw in frames:
        selfcal.observe(raw, dt, d, offsets, axes, offset_prior * selfcal.OFFSET_INFORMATION,
                        axis_prior * selfcal.AXIS_INFORMATION, 2.0, offset_dynamics, SAT_LOW, SAT_HIGH,
                        f["a"], f["r"], f["b"], f["s"], f["p"], f["q"])
    return f


def test_the_rotation_to_z_takes_the_axis_to_z_and_is_a_rotation():
    rng = np.random.default_rng(0)
    out = np.zeros((3, 3))
    for _ in range(50):
        n = np.array([*rng.normal(0.0, 0.2, 2), 1.0])
        n /= np.linalg.norm(n)
        selfcal.to_z(n, out)
        assert np.allclose(out @ n, [0.0, 0.0, 1.0], atol=1e-12)
        assert np.allclose(out @ out.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(out), 1.0)
    selfcal.to_z(np.array([0.0, 0.0, 1.0]), out)
    assert np.array_equal(out, np.eye(3))


def test_correct_turns_and_shifts_each_unit_but_leaves_a_railed_one_as_it_came():
    rng = np.random.default_rng(1)
    raw = rng.normal(0.0, 5.0, (3, 3))
    b = rng.normal(0.0, 0.3, (3, 3))
    q = np.array([_tilt(tuple(rng.normal(0.0, 0.1, 3))) for _ in range(3)])
    out = np.zeros((3, 3))
    selfcal.correct(raw, b, q, SAT_LOW, SAT_HIGH, out)
    assert np.allclose(out, np.einsum("uij,uj->ui", q, raw - b), atol=1e-12)
    raw[1, 2] = SAT_HIGH + 1e-6  # a rail: the filter's saturation rule needs the value untouched
    selfcal.correct(raw, b, q, SAT_LOW, SAT_HIGH, out)
    assert np.array_equal(out[1], raw[1]) and not np.array_equal(out[0], raw[0])


def test_the_sphere_fit_finds_each_units_offsets_at_rest():
    offsets = np.random.default_rng(2).uniform(-0.6, 0.6, (3, 3))
    frames = static_readings(DEFAULT_GEOMETRY, 2000, 3) + offsets
    f = observe_all(frames, True, False)
    # the dropped |b|² term biases by about |b|²/2g: 0.02 m/s² here
    assert np.abs(f["b"] - offsets).max() < 0.03 and np.abs(f["b"] - offsets).mean() < 0.015
    assert np.array_equal(f["q"], np.repeat(np.eye(3)[None], 3, 0))  # axes not fitted


def test_the_prior_holds_the_offsets_at_zero_until_the_readings_outweigh_it():
    offsets = np.full((3, 3), 0.5)
    frames = static_readings(DEFAULT_GEOMETRY, 40, 4) + offsets
    weak = observe_all(frames, True, False, offset_prior=0.01)["b"]
    strong = observe_all(frames, True, False, offset_prior=100.0)["b"]
    assert np.abs(strong).max() < 0.05  # 40 frames against 100 s of prior
    assert np.abs(weak - offsets).mean() < 0.2 * np.abs(strong - offsets).mean()


def test_the_hinge_fit_finds_where_the_tilted_units_see_the_elbow_axis():
    tilts = {"tilt_upper": (0.05, -0.04, 0.02), "tilt_fore": (-0.03, 0.06, -0.05)}
    geometry = replace(DEFAULT_GEOMETRY, **tilts)
    f = observe_all(static_readings(geometry, 2000, 5), False, True)
    for u, name in enumerate(tilts):
        want = _tilt(tilts[name]).T @ [0.0, 0.0, 1.0]  # the unit's frame is the segment's turned by the tilt
        got = f["q"][u].T @ [0.0, 0.0, 1.0]
        assert np.degrees(np.arccos(min(1.0, want @ got))) < 0.2
        assert np.degrees(np.arccos(want[2])) > 2.0  # and the tilt was there to find
    assert np.array_equal(f["q"][2], np.eye(3))  # the hand has no hinge
    assert np.array_equal(f["b"], np.zeros((3, 3)))  # offsets not fitted


def test_offset_dynamics_weighs_a_frame_by_its_units_dynamic_part():
    frames = static_readings(DEFAULT_GEOMETRY, 50, 8)
    dyn = 0.8 * np.eye(3)  # every unit's dynamic part 0.8 m/s² long
    weighted = observe_all(frames, True, False, dyn=dyn, offset_dynamics=0.4)
    scaled = observe_all(frames, True, False, dyn=dyn, dt=0.03 / (1.0 + (0.8 / 0.4) ** 2))
    assert np.allclose(weighted["a"], scaled["a"], rtol=1e-12) and np.allclose(weighted["r"], scaled["r"], rtol=1e-12)
    assert not np.allclose(weighted["a"], observe_all(frames, True, False, dyn=dyn)["a"])


def test_a_diverged_state_is_not_observed_and_the_fits_stay_bounded():
    frames = static_readings(DEFAULT_GEOMETRY, 200, 6)
    wild = observe_all(frames, True, True, dyn=np.full((3, 3), 1e6))
    assert np.array_equal(wild["b"], np.zeros((3, 3))) and np.array_equal(wild["s"], np.zeros((6, 6)))
    nan = observe_all(frames, True, True, dyn=np.full((3, 3), np.nan))
    assert np.array_equal(nan["a"], np.zeros((3, 3, 3)))
    far = observe_all(frames + 30.0, True, True, offset_prior=0.01)  # offsets no unit has
    assert np.abs(far["b"]).max() <= selfcal.OFFSET_LIMIT and np.abs(far["p"]).max() <= selfcal.AXIS_LIMIT


@pytest.fixture(scope="module")
def slow():
    spec = ScenarioSpec(seed=21, regime="slow", duration=40.0, jitter=0.1, noise=HELDOUT_LIKE)
    return spec, spec.simulate()


@pytest.mark.parametrize("config", [FITS, replace(FITS, hypotheses=3, spawn_every=20),
                                    replace(FITS, fit_axes=False), replace(FITS, fit_offsets=False)],
                         ids=["one", "bank", "offsets", "axes"])
def test_fits_stream_to_the_bits_of_a_batch_and_are_causal(slow, config):
    _, sc = slow
    t, obs = sc.frames.t[:200], sc.frames.observed[:200]
    k = KalmanEstimator(config, sc.geometry)
    batch = k.run(t, obs)
    fitted = k.fitted
    k.reset()
    stream = np.array([k.step(ti, oi) for ti, oi in zip(t, obs)])
    assert np.array_equal(batch, stream)
    assert all(np.array_equal(fitted[key], k.fitted[key]) for key in fitted)
    changed = obs.copy()
    changed[120:] += 2.0
    assert np.array_equal(k.run(t, changed)[:120], batch[:120])


def test_the_fits_learn_the_units_of_a_simulated_stream_and_the_pose_gains(slow):
    spec, sc = slow
    t, obs = sc.frames.t, sc.frames.observed
    cfg = replace(KalmanConfig(), hypotheses=4, spawn_every=20, pull=(0, 0, 0, 0, 0.5, 1, 4))
    plain = KalmanEstimator(cfg, sc.geometry).run(t, obs)
    k = KalmanEstimator(replace(cfg, fit_offsets=True, fit_axes=True), sc.geometry)
    fitted = k.run(t, obs)
    # the stream's true offsets and mounts, from the simulator's own streams
    _, _, unit_rng, _, mount_rng = streams(spec.seed)
    true = unit_rng.uniform(-1.0, 1.0, (3, 3)) * spec.noise.zero_offset * G / 32.0
    tilted = misplace(spec.geometry, spec.noise, mount_rng)
    assert np.sqrt(((k.fitted["offsets"] - true) ** 2).mean()) < 0.6 * np.sqrt((true ** 2).mean())
    for u, tilt in enumerate((tilted.tilt_upper, tilted.tilt_fore)):
        want = _tilt(tilt).T @ [0.0, 0.0, 1.0]
        assert np.arccos(min(1.0, want @ k.fitted["axes"][u])) < 0.5 * np.arccos(want[2])
    err = [aligned_error_sums(sc.frames.angles, e, sc.geometry).value("aligned_positions", "mae")
           for e in (plain, fitted)]
    assert err[1] < err[0]


def test_a_right_arm_with_fits_is_the_mirrored_left_arm(slow):
    left, right = left_and_mirrored_right(FITS, slow[1], 150)
    assert np.allclose(left, right, atol=1e-9)


def test_gyro_rates_turn_with_their_unit():
    from evo.estimator.kalman.config import gyro_config
    from evo.fitness.scenario import GyroSpec
    sc = ScenarioSpec(seed=4, regime="slow", duration=8.0, noise=HELDOUT_LIKE,
                      gyro=GyroSpec(zero_offset=1.0, noise=0.3), calibration=1.0).simulate()
    k = KalmanEstimator(replace(gyro_config(), fit_offsets=True, fit_axes=True), sc.geometry)
    est = k.run(sc.frames.t, sc.frames.observed, sc.frames.gyro)
    assert np.isfinite(est).all()
    q = k._fit["q"]
    g, out = np.arange(9.0).reshape(3, 3), np.zeros((3, 3))
    selfcal.turn_rates(g, q, out)
    assert np.allclose(out, np.einsum("uij,uj->ui", q, g))


def test_fit_keys_are_written_only_when_used_and_validated(tmp_path):
    assert not any(key in dumps_kalman_config(KalmanConfig()) for key in FIT_KEYS)
    path = tmp_path / "fit.toml"
    path.write_text(dumps_kalman_config(FITS))
    assert load_kalman_config(path) == FITS
    assert all(key in path.read_text() for key in FIT_KEYS)
    for key, value in (("offset_prior", "0.0"), ("axis_dynamics", "-1.0"), ("fit_axes", '"yes"'),
                       ("offset_dynamics", "-0.5")):
        text = dumps_kalman_config(FITS)
        line = next(line for line in text.splitlines() if line.startswith(f"{key} ="))
        path.write_text(text.replace(line, f"{key} = {value}"))
        with pytest.raises(ConfigError, match=rf"fit\.toml: .*{key}"):
            load_kalman_config(path)


def test_a_fit_space_fixes_the_fits_and_searches_their_priors():
    from evo.estimator.kalman.space import KalmanSpace
    space = KalmanSpace(bank=True, pull=True, fit=True)
    names = [n for n, _, _ in KALMAN_FIT_GENES]
    assert list(space.genes.names[-3:]) == names
    cfg = space.decode(space.seeds()[0])
    assert cfg.fit_offsets and cfg.fit_axes and space.decode(space.encode(cfg)) == cfg
    assert KalmanSpace.from_dict(space.to_dict()) == space
    with pytest.raises(ConfigError, match="units' fits"):
        space.encode(replace(cfg, fit_axes=False))
    with pytest.raises(ConfigError, match="fit genes belong"):
        KalmanSpace(ranges=(*KalmanSpace().ranges, KALMAN_FIT_GENES[0]))
    with pytest.raises(ConfigError, match=r"s\.toml: fit"):
        KalmanSpace.from_dict({"family": "kalman", "fit": 1}, "s.toml")
    assert "fit" not in KalmanSpace(bank=True, pull=True).to_dict()


def test_the_committed_fit_configs_load_fit_and_round_trip_through_the_fit_space():
    from pathlib import Path

    from evo.estimator import load_config
    from evo.estimator.kalman.space import KalmanSpace
    runs = Path(__file__).resolve().parents[1] / "runs"
    space = KalmanSpace(bank=True, pull=True, fit=True)
    for path in (runs / "kalman-fit-slow" / "best_export.toml", runs / "kalman" / "pull-slow-fit.toml"):
        cfg = load_config(path)
        assert space.decode(space.encode(cfg)) == cfg.without_provenance()
    for name in ("bank-all-fit", "bank-all-pull-fit"):  # a base config with the fits added, nothing else
        cfg = load_config(runs / "kalman" / f"{name}.toml")
        base = load_config(runs.parent / dict(cfg.provenance)["base"])
        assert cfg.fit_offsets and cfg.fit_axes
        assert replace(cfg, fit_offsets=False, fit_axes=False).without_provenance() == base.without_provenance()
