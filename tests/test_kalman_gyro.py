"""The kalman family with gyros (issue 13): the exact gyro measurement, the plain reference,
streaming, gaps, the right arm, the calibration start, the no-gyro path unchanged, the
config keys and the gyro genes (evo/estimator/kalman/, docs/model.md "Kalman with gyros")."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evo.arm.geometry import CALIBRATION_POSE, DEFAULT_GEOMETRY
from evo.arm.kinematics import sensor_angular_velocity
from evo.errors import ConfigError
from evo.estimator.kalman import KalmanConfig, KalmanEstimator, load_kalman_config
from evo.estimator.kalman.config import KALMAN_GYRO_GENES, gyro_config
from evo.estimator.kalman.model import angular_velocities
from evo.estimator.kalman.space import KalmanSpace, default_space
from evo.fitness.aligned import aligned_error_sums
from evo.fitness.metrics import error_sums
from evo.fitness.scenario import NoiseSpec, ScenarioSpec
from evo.fitness.scenarios import HELDOUT_GYRO, with_gyro

ROOT = Path(__file__).resolve().parents[1]
# a plain gyro filter the reference can follow (no reading biases, no candidates)
GYRO = replace(gyro_config(), gyro_bias=False)


@pytest.fixture(scope="module")
def scenario():
    spec = ScenarioSpec(seed=7, regime="medium", duration=8.0, noise=NoiseSpec(idle_noise=0.7))
    return with_gyro(spec, HELDOUT_GYRO).simulate()


def mirrored(frames_obs: np.ndarray, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What a right arm's units report for a left arm's motion: readings' y and rates' x, z negated."""
    obs, g = frames_obs.copy(), gyro.copy()
    obs[..., 1] *= -1.0
    g[..., 0] *= -1.0
    g[..., 2] *= -1.0
    return obs, g


def test_angular_velocities_are_the_kinematics_exact_rates():
    rng = np.random.default_rng(3)
    a, da = rng.normal(size=(2, 50, 7)) * np.array([1.5, 4.0])[:, None, None]
    want = sensor_angular_velocity(a, da, DEFAULT_GEOMETRY)
    out = np.zeros((3, 3))
    for i in range(50):
        angular_velocities(a[i], da[i], out)
        assert np.abs(out - want[i]).max() < 1e-12
    assert np.abs(want).max() > 1.0  # the rates are not trivially small


@pytest.mark.parametrize("cfg,side,frames,tol", [
    (GYRO, "left", slice(0, 60), 1e-6),
    (replace(GYRO, gyro_bias=True), "left", slice(0, 50), 1e-6),
    # a static start in the motion, after the calibration pose
    (replace(GYRO, start="static", state="rates", iterations=1), "right", slice(36, 48), 1e-7),
])
def test_compiled_gyro_filter_equals_the_plain_reference(scenario, cfg, side, frames, tol):
    # equal to rounding at the start; the filter's chaos grows the rounding differences later
    from evo.estimator.kalman import reference
    f = scenario.frames
    t, obs, g = f.t[frames], f.observed[frames], f.gyro[frames].copy()
    g[40 - frames.start:43 - frames.start] = np.nan  # a MotionPlus gap: those frames use the readings alone
    g[45 - frames.start, 1] = np.nan  # one unit missing in one frame
    geometry = replace(scenario.geometry, side=side)
    if side == "right":
        obs, g = mirrored(obs, g)
    got = KalmanEstimator(cfg, geometry).run(t, obs, g)
    assert np.abs(got - reference.estimate(t, obs, cfg, geometry, g)).max() < tol
    moving = got[int(np.sum(t < t[0] + cfg.calibration)):] if cfg.start == "calibration" else got
    assert np.abs(moving - moving[0]).max() > 0.01  # it moved: the comparison is not of constants


def test_streaming_equals_batch_and_is_causal_with_gyro_and_gaps(scenario):
    f = scenario.frames
    g = f.gyro.copy()
    g[100:110] = np.nan
    k = KalmanEstimator(gyro_config(), scenario.geometry)
    batch = k.run(f.t, f.observed, g)
    k.reset()
    assert np.array_equal(batch, np.array([k.step(a, b, c) for a, b, c in zip(f.t, f.observed, g)]))
    changed = g.copy()
    changed[150:] += 0.3
    again = k.run(f.t, f.observed, changed)
    assert np.array_equal(again[:150], batch[:150]) and not np.array_equal(again[150:], batch[150:])


@pytest.mark.parametrize("changes", [
    {"candidates": True, "bias": True, "gyro_bias": True},
    {"state": "rates", "iterations": 1, "start": "middle", "gyro_bias": True},
])
def test_gyro_variants_stream_as_they_batch(scenario, changes):
    f = scenario.frames
    t, obs, g = f.t[:80], f.observed[:80], f.gyro[:80]
    k = KalmanEstimator(replace(gyro_config(), **changes), scenario.geometry)
    batch = k.run(t, obs, g)
    k.reset()
    assert np.array_equal(batch, np.array([k.step(a, b, c) for a, b, c in zip(t, obs, g)]))
    assert np.isfinite(batch).all() and k.repairs == 0


def test_right_arm_is_the_mirrored_left_arm_with_gyro(scenario):
    f = scenario.frames
    obs, g = mirrored(f.observed, f.gyro)
    left = KalmanEstimator(gyro_config(), scenario.geometry).run(f.t, f.observed, f.gyro)
    right = KalmanEstimator(gyro_config(), replace(scenario.geometry, side="right")).run(f.t, obs, g)
    assert np.allclose(left, right, atol=1e-9)
    # not mirroring the rates gives another answer: the un-mirroring is doing something
    wrong = KalmanEstimator(gyro_config(), replace(scenario.geometry, side="right")).run(f.t, obs, f.gyro)
    assert np.abs(wrong - left).max() > 0.05


def test_a_frame_without_gyro_is_the_filter_without_gyro_bit_for_bit(scenario):
    f = scenario.frames
    for base in (KalmanConfig(), replace(KalmanConfig(), start="calibration", state="rates")):
        plain = KalmanEstimator(base, scenario.geometry).run(f.t, f.observed)
        gaps = KalmanEstimator(replace(base, gyro=True), scenario.geometry).run(f.t, f.observed,
                                                                              np.full_like(f.gyro, np.nan))
        assert np.array_equal(plain, gaps)
        # a config without gyro ignores a stream's gyro
        assert np.array_equal(plain, KalmanEstimator(base, scenario.geometry).run(f.t, f.observed, f.gyro))


def test_a_gyro_config_refuses_a_stream_without_gyro_in_one_line(scenario):
    k = KalmanEstimator(gyro_config(), scenario.geometry)
    with pytest.raises(ValueError, match=r"gyro = true.*no gyro columns"):
        k.run(scenario.frames.t, scenario.frames.observed)
    with pytest.raises(ValueError, match="no gyro columns"):
        k.step(0.0, scenario.frames.observed[0])
    with pytest.raises(ValueError, match="finite numbers or NaN"):
        k.run(scenario.frames.t, scenario.frames.observed, np.full_like(scenario.frames.gyro, np.inf))


def test_the_calibration_start_holds_the_pose_and_takes_the_zero_offsets(scenario):
    f = scenario.frames
    k = KalmanEstimator(gyro_config(), scenario.geometry)
    est = k.run(f.t, f.observed, f.gyro)
    hold = f.t < f.t[0] + gyro_config().calibration
    assert 20 < hold.sum() < len(f.t)
    assert np.array_equal(est[hold], np.broadcast_to(CALIBRATION_POSE, (hold.sum(), 7)))
    # the offsets are the mean rates of the hold: the simulator's unit zero offsets, plus noise
    assert np.allclose(k._goffset, f.gyro[hold].mean(axis=0), atol=1e-12)
    true_offset = (f.gyro[hold] - f.gyro_truth[hold]).mean(axis=0)
    assert np.abs(k._goffset).max() > 0.01 and np.abs(k._goffset - true_offset).max() < 1e-12


def test_gyro_makes_the_heading_observable_and_bounded_over_60_s():
    spec = with_gyro(ScenarioSpec(seed=21, regime="slow", duration=60.0, noise=NoiseSpec(idle_noise=0.7)),
                     HELDOUT_GYRO)
    sc = spec.simulate()
    f = sc.frames
    cfg = load_kalman_config(ROOT / "runs" / "kalman-gyro" / "kalman-gyro.toml")
    without = replace(cfg, gyro=False, gyro_bias=False)
    est = KalmanEstimator(cfg, sc.geometry).run(f.t, f.observed, f.gyro)
    est0 = KalmanEstimator(without, sc.geometry).run(f.t, f.observed, f.gyro)
    raw = error_sums(f.angles, est, sc.geometry).value("positions", "mae")
    raw0 = error_sums(f.angles, est0, sc.geometry).value("positions", "mae")
    assert raw < 0.12 and raw < 0.5 * raw0
    late = f.t > f.t[-1] - 10.0  # the last 10 s: the heading has not drifted away
    heading = aligned_error_sums(f.angles[late], est[late], sc.geometry).value("heading", "mae")
    assert heading < 15.0


def test_old_config_files_load_and_mean_what_they_meant():
    for name in ("fast", "medium", "slow"):
        path = ROOT / "runs" / "kalman" / f"{name}.toml"
        cfg = load_kalman_config(path)
        assert not cfg.gyro and not cfg.gyro_bias and cfg.start != "calibration"
        # the gyro keys are written only when used: an old config writes its old table
        assert "gyro" not in cfg.to_dict()["kalman"]


def test_gyro_config_round_trips_and_bad_gyro_keys_name_the_key(tmp_path):
    from evo.estimator.kalman import save_kalman_config
    cfg = replace(gyro_config(), gyro_measurement=(0.01, 0.02, 0.03), calibration=1.5)
    save_kalman_config(cfg, tmp_path / "g.toml")
    assert load_kalman_config(tmp_path / "g.toml") == cfg
    for key, value in (("gyro_measurement", [0.1, -0.1, 0.1]), ("gyro", 1), ("calibration", 0.0),
                       ("gyro_bias_walk", 0.0), ("start", "resting")):
        data = cfg.to_dict()
        data["kalman"][key] = value
        with pytest.raises(ConfigError, match=rf"my\.toml: .*{key}"):
            KalmanConfig.from_dict(data, "my.toml")


def test_gyro_genes_only_in_a_gyro_space():
    plain, gyro = default_space(), default_space(gyro=True)
    assert plain == KalmanSpace() and "gyro" not in plain.to_dict()
    names = {n for n, _, _ in KALMAN_GYRO_GENES}
    assert not names & set(plain.genes.names) and names <= set(gyro.genes.names)
    assert "init_angle" not in gyro.genes.names  # the calibration start does not use it
    assert gyro.decode(gyro.seeds()[0]) == gyro_config()
    u = np.random.default_rng(1).random((10, gyro.genes.dim))
    for g in gyro.genes.from_unit(u):
        c = gyro.decode(g)
        assert c.gyro and c.start == "calibration" and gyro.decode(gyro.encode(c)) == c
    assert KalmanSpace.from_dict(gyro.to_dict(), "s.toml") == gyro
    with pytest.raises(ConfigError, match="s.toml: .*unknown gene 'gyro_hand'"):
        KalmanSpace.from_dict({"family": "kalman", "ranges": {"gyro_hand": [0.01, 1.0]}}, "s.toml")
    with pytest.raises(ConfigError, match="s.toml: gyro"):
        KalmanSpace.from_dict({"family": "kalman", "gyro": "yes"}, "s.toml")
    with pytest.raises(ConfigError, match="gyro form"):
        gyro.encode(KalmanConfig())
    tuned = load_kalman_config(ROOT / "runs" / "kalman-gyro" / "kalman-gyro.toml")
    assert gyro.decode(gyro.encode(tuned)) == tuned.without_provenance()


def test_estimate_runs_a_gyro_config_on_a_gyro_file_and_refuses_one_without(tmp_path, capsys):
    from evo.cli import main
    from evo.estimator.kalman import save_kalman_config
    cfg = tmp_path / "g.toml"
    save_kalman_config(gyro_config(), cfg)
    plain, gyro = tmp_path / "plain.csv", tmp_path / "gyro.csv"
    assert main(["simulate", "--duration", "3", "-o", str(plain)]) == 0
    assert main(["simulate", "--duration", "3", "--gyro", "--calibration", "1", "-o", str(gyro)]) == 0
    assert main(["estimate", str(gyro), "--config", str(cfg), "-o", str(tmp_path / "e.csv")]) == 0
    capsys.readouterr()
    assert main(["estimate", str(plain), "--config", str(cfg), "-o", str(tmp_path / "refused.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no gyro columns" in err
    assert not (tmp_path / "refused.csv").exists()
