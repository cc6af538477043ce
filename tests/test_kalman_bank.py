"""The Kalman filter's hypothesis bank (evo.estimator.kalman.bank; issue 11): the static
twins it spawns on really have the leader's gravity readings, it is deterministic, it never
holds more filters than asked, and its keys are validated and written only when used (that
it is causal and streams to the bits of a batch: tests/test_kalman.py). What it buys is
measured, not tested (docs/model.md "Static twins and the hypothesis bank")."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.arm.kinematics import sensor_readings
from evo.errors import ConfigError
from evo.estimator.kalman import KalmanConfig, KalmanEstimator, dumps_kalman_config, load_kalman_config
from evo.estimator.kalman.bank import far_twins, twins
from evo.estimator.kalman.config import BANK_KEYS
from evo.estimator.kalman.model import arm_numbers
from evo.fitness.aligned import aligned_frame_errors
from evo.fitness.scenario import NoiseSpec, ScenarioSpec
from kalman_helpers import left_and_mirrored_right  # tests/ is on the path (conftest)

BANK = replace(KalmanConfig(), hypotheses=3)
LOWER, UPPER = np.array(DEFAULT_GEOMETRY.limits.lower), np.array(DEFAULT_GEOMETRY.limits.upper)


@pytest.fixture(scope="module")
def scenario():
    return ScenarioSpec(seed=11, regime="slow", duration=12.0, noise=NoiseSpec(idle_noise=0.7)).simulate()


def static(angles: np.ndarray) -> np.ndarray:
    z = np.zeros((1, 7))
    return sensor_readings(angles[None], z, z, DEFAULT_GEOMETRY)[0]


def test_twins_have_the_gravity_readings_of_the_pose_and_other_end_points():
    pose = np.array([-0.8, 1.0, 0.3, 1.2, 0.4, 0.3, 0.2])
    found = twins(pose, arm_numbers(DEFAULT_GEOMETRY), LOWER, UPPER, 8, np.random.default_rng(0))
    assert len(found) >= 2
    for twin in found:  # checked with the simulator's own sensor model
        assert np.abs(static(twin) - static(pose)).max() < 1e-3
        assert np.all(twin >= LOWER) and np.all(twin <= UPPER)
    d, _ = aligned_frame_errors(np.repeat(pose[None], len(found), 0), np.array(found), DEFAULT_GEOMETRY)
    assert d.mean(axis=1).max() > 0.1


def test_far_twins_keeps_only_poses_far_from_the_bank_and_each_other():
    pose = np.array([-0.8, 1.0, 0.3, 1.2, 0.4, 0.3, 0.2])
    near = pose + 1e-4
    far = np.array([0.49, 0.73, -0.12, 1.2, -0.19, -0.92, -0.41])
    assert [list(p) for p in far_twins([near, far, far + 1e-4], [pose], DEFAULT_GEOMETRY, 0.05)] == [list(far)]
    assert far_twins([], [pose], DEFAULT_GEOMETRY, 0.05) == []


def test_the_bank_spawns_and_is_deterministic(scenario):
    # streaming equals batch and causality: tests/test_kalman.py runs its test on a bank too
    t, obs = scenario.frames.t, scenario.frames.observed
    k = KalmanEstimator(BANK, scenario.geometry)
    batch = k.run(t, obs)
    assert k.hypotheses > 1
    assert np.array_equal(KalmanEstimator(BANK, scenario.geometry).run(t, obs), batch)  # one seeded generator per stream
    k.run(t[:50], obs[:50])
    assert np.array_equal(k.run(t, obs), batch)  # run() starts the stream and its generator afresh


def test_the_bank_hook_sees_every_filter_of_every_frame_and_changes_nothing(scenario):
    t, obs = scenario.frames.t, scenario.frames.observed
    k = KalmanEstimator(BANK, scenario.geometry)
    seen = []
    k.on_bank_frame = lambda filters, leader: seen.append((filters.copy(), leader))
    est = k.run(t, obs)
    assert np.array_equal(est, KalmanEstimator(BANK, scenario.geometry).run(t, obs))
    assert len(seen) == len(t)
    assert {len(f) for f, _ in seen} == {1, 2, 3}  # it spawned, up to the bank's size
    for (filters, leader), angles in zip(seen, est):
        assert np.array_equal(filters[leader], angles)  # the estimate is the leader's


def test_the_bank_never_holds_more_than_asked_and_stays_finite(scenario):
    t, obs = scenario.frames.t, scenario.frames.observed.copy()
    for n in (2, 4):
        k = KalmanEstimator(replace(BANK, hypotheses=n, spawn_every=3), scenario.geometry)
        held = []
        for a, b in zip(t[:150], obs[:150]):
            k.step(a, b)
            held.append(k.hypotheses)
        assert max(held) == n
    obs[50] = 1e150
    k = KalmanEstimator(BANK, scenario.geometry)
    est = k.run(t, obs)
    assert np.isfinite(est).all() and k.repairs >= 1


def test_one_hypothesis_is_the_single_filter_and_writes_no_bank_keys(scenario):
    t, obs = scenario.frames.t, scenario.frames.observed
    one = replace(KalmanConfig(), hypotheses=1, spawn_every=3, forget=0.5)
    assert np.array_equal(KalmanEstimator(one, scenario.geometry).run(t, obs),
                          KalmanEstimator(KalmanConfig(), scenario.geometry).run(t, obs))
    text = dumps_kalman_config(KalmanConfig())
    assert not any(key in text for key in BANK_KEYS)
    assert all(key in dumps_kalman_config(BANK) for key in BANK_KEYS)


@pytest.mark.parametrize("key,value", [
    ("hypotheses", 0), ("hypotheses", 2.5), ("spawn_every", 0), ("spawn_starts", 0),
    ("spawn_distance", 0.0), ("forget", 0.0), ("forget", 1.5),
])
def test_bad_bank_keys_name_the_file_and_key(tmp_path, key, value):
    path = tmp_path / "bank.toml"
    text = dumps_kalman_config(BANK).replace(f"{key} = {getattr(BANK, key)}", f"{key} = {value}")
    assert f"{key} = {value}" in text
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf"bank\.toml: .*{key}"):
        load_kalman_config(path)


def test_a_bank_space_fixes_the_bank_and_old_space_files_mean_the_single_filter(tmp_path):
    from evo.estimator.kalman.space import BANK, KalmanSpace
    space = KalmanSpace(bank=True)
    assert all(getattr(space.base, k) == v for k, v in BANK.items())
    cfg = space.decode(space.seeds()[0])
    assert cfg.hypotheses == BANK["hypotheses"] and space.decode(space.encode(cfg)) == cfg
    with pytest.raises(ConfigError, match="hypothesis bank"):
        space.encode(KalmanConfig())  # a single filter is outside a bank space
    assert KalmanSpace.from_dict(space.to_dict()) == space
    old = KalmanSpace().to_dict()
    assert "bank" not in old and KalmanSpace.from_dict(old).base.hypotheses == 1
    with pytest.raises(ConfigError, match=r"s\.toml: bank"):
        KalmanSpace.from_dict({**old, "bank": "yes"}, "s.toml")


def test_a_pull_space_searches_the_wrists_pulls_and_only_those(tmp_path):
    from evo.estimator.kalman.space import PULL, KalmanSpace
    space = KalmanSpace(bank=True, pull=True)
    assert [n for n in space.genes.names if n.startswith("pull")] == ["pull_a5", "pull_a6", "pull_a7"]
    seed = space.decode(space.seeds()[0])
    assert seed.pull == PULL and seed.hypotheses == 4
    moved = space.decode([*space.seeds()[0][:-3], 0.1, 0.2, 0.3])
    assert moved.pull == (0, 0, 0, 0, 0.1, 0.2, 0.3) and space.decode(space.encode(moved)) == moved
    with pytest.raises(ConfigError, match="pull_a5"):
        space.encode(replace(seed, pull=(0.0,) * 7))  # no pull: outside a pull space
    with pytest.raises(ConfigError, match="pull"):
        space.encode(replace(seed, pull=(1.0, 0, 0, 0, 0.5, 1, 4)))  # a pull the space does not search
    assert KalmanSpace.from_dict(space.to_dict()) == space
    assert "pull" not in KalmanSpace(bank=True).to_dict()
    for bad, named in (({"pull": "yes"}, r"s\.toml: pull"), ({"ranges": {"pull_a5": [0.1, 1.0]}}, "pull_a5")):
        with pytest.raises(ConfigError, match=named):
            KalmanSpace.from_dict({"family": "kalman", **bad}, "s.toml")


def test_evolve_searches_the_deviations_of_a_bank(tmp_path):
    from evo.cli import main
    from evo.estimator import load_config
    space = tmp_path / "bank-space.toml"
    space.write_text('family = "kalman"\nbank = true\n')
    assert main(["evolve", "--name", "kb", "--estimator", "kalman", "--regime", "slow", "--generations", "2",
                 "--population", "4", "--scenarios-count", "1", "--scenario-duration", "2", "--runs-dir",
                 str(tmp_path), "--n-jobs", "1", "--space", str(space), "--quiet"]) == 0
    assert main(["export", str(tmp_path / "kb"), "-o", str(tmp_path / "kb.toml")]) == 0
    cfg = load_config(tmp_path / "kb.toml")
    assert isinstance(cfg, KalmanConfig) and cfg.hypotheses == 4 and cfg.spawn_every == 20


def test_a_right_arm_bank_is_the_mirrored_left_arm_bank(scenario):
    left, right = left_and_mirrored_right(BANK, scenario, 120)
    assert np.allclose(left, right, atol=1e-9)


def test_a_gyro_filter_runs_as_a_bank():
    from evo.estimator.kalman.config import gyro_config
    from evo.fitness.scenario import GyroSpec
    sc = ScenarioSpec(seed=4, regime="medium", duration=6.0, noise=NoiseSpec(idle_noise=0.7),
                      gyro=GyroSpec(zero_offset=1.0, noise=0.3), calibration=1.0).simulate()
    cfg = replace(gyro_config(), hypotheses=3, spawn_every=5)
    k = KalmanEstimator(cfg, sc.geometry)
    est = k.run(sc.frames.t, sc.frames.observed, sc.frames.gyro)
    assert np.isfinite(est).all() and k.hypotheses > 1
    k.reset()
    stream = np.array([k.step(a, b, g) for a, b, g in zip(sc.frames.t, sc.frames.observed, sc.frames.gyro)])
    assert np.array_equal(est, stream)


def test_the_committed_bank_configs_round_trip_through_the_bank_space():
    from pathlib import Path

    from evo.estimator import load_config
    from evo.estimator.kalman.space import KalmanSpace
    runs = Path(__file__).resolve().parents[1] / "runs"
    space = KalmanSpace(bank=True)
    paths = [*sorted((runs / "kalman").glob("*-bank*.toml")), runs / "kalman-bank-all" / "best_export.toml"]
    assert len(paths) == 6
    for path in paths:
        cfg = load_config(path)
        assert cfg.hypotheses == 4 and space.decode(space.encode(cfg)) == cfg.without_provenance()


def test_the_committed_pull_configs_round_trip_through_the_pull_space():
    from pathlib import Path

    from evo.estimator import load_config
    from evo.estimator.kalman.space import KalmanSpace
    runs = Path(__file__).resolve().parents[1] / "runs"
    space = KalmanSpace(bank=True, pull=True)
    paths = [runs / "kalman" / "bank-all-pull.toml", runs / "kalman-pull-slow" / "best_export.toml"]
    for path in paths:
        cfg = load_config(path)
        assert cfg.pull[:4] == (0.0,) * 4 and min(cfg.pull[4:]) > 0
        assert space.decode(space.encode(cfg)) == cfg.without_provenance()
