"""The kalman estimator family (evo.estimator.kalman): exact sensor model, streaming equals
batch, causal, limits, saturation, covariance repair, config validation (issue 11)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.arm.kinematics import sensor_readings
from evo.errors import ConfigError
from evo.estimator.kalman import (
    KALMAN_GENES, KalmanConfig, KalmanEstimator, dumps_kalman_config, load_kalman_config, save_kalman_config,
)
from evo.estimator.kalman.estimator import SAT_HIGH, SAT_LOW
from evo.estimator.kalman.model import arm_numbers, readings
from evo.fitness.metrics import error_sums
from evo.fitness.scenario import NoiseSpec, ScenarioSpec


@pytest.fixture(scope="module")
def scenario():
    return ScenarioSpec(seed=11, regime="medium", duration=8.0, noise=NoiseSpec(idle_noise=0.7)).simulate()


def test_measurement_function_is_the_simulators_sensor_model():
    rng = np.random.default_rng(0)
    for geometry in (DEFAULT_GEOMETRY, DEFAULT_GEOMETRY.scaled(0.34, 0.3)):
        a, da, dda = rng.normal(size=(3, 20, 7)) * np.array([1.0, 3.0, 30.0])[:, None, None]
        want = sensor_readings(a, da, dda, geometry)
        arm, scratch, out = arm_numbers(geometry), np.zeros((3, 3, 3)), np.zeros((3, 3))
        for i in range(20):
            readings(a[i], da[i], dda[i], arm, scratch, out)
            assert np.abs(out - want[i]).max() < 1e-12


@pytest.mark.parametrize("config", [KalmanConfig(), replace(KalmanConfig(), hypotheses=3),
                                    replace(KalmanConfig(), hypotheses=3, pull=(0, 0, 0, 0, 0.5, 1, 4))],
                         ids=["one", "bank", "bank-pull"])
def test_streaming_equals_batch_and_is_causal(scenario, config):
    t, obs = scenario.frames.t, scenario.frames.observed
    k = KalmanEstimator(config, scenario.geometry)
    batch = k.run(t, obs)
    k.reset()
    stream = np.array([k.step(ti, oi) for ti, oi in zip(t, obs)])
    assert np.array_equal(batch, stream)
    # a later reading changes nothing before it
    changed = obs.copy()
    changed[150:] += 5.0
    assert np.array_equal(k.run(t, changed)[:150], batch[:150])
    assert not np.array_equal(k.run(t, changed)[150:], batch[150:])


def test_tracks_the_motion_far_better_than_zeros(scenario):
    k = KalmanEstimator(KalmanConfig(), scenario.geometry)
    est = k.run(scenario.frames.t, scenario.frames.observed)
    err = error_sums(scenario.frames.angles, est, scenario.geometry).value("positions", "mae")
    zeros = error_sums(scenario.frames.angles, np.zeros_like(est), scenario.geometry).value("positions", "mae")
    assert np.isfinite(est).all() and err < 0.6 * zeros


def test_angles_stay_inside_the_joint_limits(scenario):
    obs = scenario.frames.observed * 1.7  # readings no arm of this size can give
    est = KalmanEstimator(KalmanConfig(), scenario.geometry).run(scenario.frames.t, obs)
    lim = scenario.geometry.limits
    assert np.all(est >= np.array(lim.lower) - 1e-12) and np.all(est <= np.array(lim.upper) + 1e-12)
    free = KalmanEstimator(replace(KalmanConfig(), clamp=False), scenario.geometry).run(scenario.frames.t, obs)
    assert np.isfinite(free).all()


def test_saturated_axes_follow_the_chosen_rule(scenario):
    t, obs = scenario.frames.t, scenario.frames.observed.copy()
    sat = obs.copy()
    sat[100:110, 2, 0] = SAT_HIGH + 1e-6  # a rail: only "at least this much"
    base = KalmanEstimator(replace(KalmanConfig(), saturation="drop"), scenario.geometry)
    # dropping a railed axis is the same as dropping it whatever its value
    other = sat.copy()
    other[100:110, 2, 0] = 500.0
    assert np.array_equal(base.run(t, sat), base.run(t, other))
    keep = KalmanEstimator(replace(KalmanConfig(), saturation="keep"), scenario.geometry)
    assert not np.array_equal(keep.run(t, sat), keep.run(t, other))
    assert SAT_LOW < 0 < SAT_HIGH


def test_covariance_repairs_are_counted_not_nan(scenario):
    t, obs = scenario.frames.t, scenario.frames.observed.copy()
    obs[50] = 1e150  # overflows the update's arithmetic
    k = KalmanEstimator(KalmanConfig(), scenario.geometry)
    est = k.run(t, obs)
    assert np.isfinite(est).all() and k.repairs >= 1
    k.run(scenario.frames.t, scenario.frames.observed)
    assert k.repairs == 0  # run() starts afresh


def test_right_arm_is_the_mirrored_left_arm(scenario):
    t, obs = scenario.frames.t, scenario.frames.observed
    mirrored = obs.copy()
    mirrored[..., 1] *= -1.0
    left = KalmanEstimator(KalmanConfig(), scenario.geometry).run(t, obs)
    right = KalmanEstimator(KalmanConfig(), replace(scenario.geometry, side="right")).run(t, mirrored)
    assert np.allclose(left, right, atol=1e-9)


@pytest.mark.parametrize("state,iterations,start,candidates,bias", [
    ("rates", 1, "middle", False, False), ("accelerations", 3, "static", False, False),
    ("accelerations", 2, "static", True, False), ("rates", 2, "static", True, True),
])
def test_variants_run_and_stream(scenario, state, iterations, start, candidates, bias):
    cfg = replace(KalmanConfig(), state=state, iterations=iterations, start=start, candidates=candidates, bias=bias)
    k = KalmanEstimator(cfg, scenario.geometry)
    t, obs = scenario.frames.t[:60], scenario.frames.observed[:60]
    batch = k.run(t, obs)
    k.reset()
    assert np.array_equal(batch, np.array([k.step(a, b) for a, b in zip(t, obs)]))
    assert np.isfinite(batch).all() and k.repairs == 0


def test_a_good_candidate_start_wins_the_map_cost(scenario):
    # the kernel keeps the update start of lower MAP cost: handed the true angles as
    # candidates, a filter started far off gets closer (the prior still pulls: measured
    # 0.28 m against 0.45 m without)
    from evo.estimator.kalman.filter import run_filter
    t, obs, truth = scenario.frames.t[:120], scenario.frames.observed[:120], scenario.frames.angles[:120]
    k = KalmanEstimator(replace(KalmanConfig(), start="middle", init_angle=3.0), scenario.geometry)
    errs = []
    for use in (False, True):
        k.reset()
        k._start(float(t[0]), obs[0])
        out = np.empty((len(t), 7))
        run_filter(t, obs, np.zeros_like(obs), False, k._x, k._p, k._mem, k._q, k._r, k._nd, 0, 2, 2, -39.0,
                   38.9, True, k._lower, k._upper, False, k._arm, truth, use, 1.0, out, np.zeros(len(t)), np.zeros(7))
        errs.append(error_sums(truth, out, scenario.geometry).value("positions", "mae"))
    assert errs[1] < 0.75 * errs[0]


def test_config_round_trips_through_toml(tmp_path):
    cfg = replace(KalmanConfig(), process=tuple(range(1, 8)), saturation="drop", provenance=(("run", "x"),))
    path = tmp_path / "k.toml"
    save_kalman_config(cfg, path, header="a test")
    assert load_kalman_config(path) == cfg
    assert 'family = "kalman"' in dumps_kalman_config(cfg)
    assert "pull" not in dumps_kalman_config(cfg)  # no pull: the file written before pulls existed
    pulled = replace(cfg, pull=(0, 0, 0, 0, 0.5, 1, 4))
    save_kalman_config(pulled, path)
    assert load_kalman_config(path) == pulled and "pull = [" in path.read_text()


def test_the_pull_draws_the_angles_it_is_given_to_the_middle_of_their_limits(scenario):
    t, obs = scenario.frames.t, scenario.frames.observed
    middle = 0.5 * (np.array(scenario.geometry.limits.lower) + np.array(scenario.geometry.limits.upper))
    free = KalmanEstimator(KalmanConfig(), scenario.geometry).run(t, obs)
    strong = replace(KalmanConfig(), pull=(0, 0, 0, 0, 20.0, 20.0, 20.0))
    pulled = KalmanEstimator(strong, scenario.geometry).run(t, obs)
    off = lambda a: np.abs(a - middle).mean(axis=0)  # noqa: E731
    assert np.all(off(pulled)[4:] < off(free)[4:]) and off(pulled)[4:].sum() < 0.8 * off(free)[4:].sum()
    assert np.abs(pulled[0] - free[0]).max() == 0.0  # the first frame has no time to pull over


@pytest.mark.parametrize("edit,key", [
    (lambda d: d["kalman"]["process"].__setitem__(3, 0.0), "process"),
    (lambda d: d["kalman"]["measurement"].__setitem__(0, -1.0), "measurement"),
    (lambda d: d["kalman"].__setitem__("init_rate", 0), "init_rate"),
    (lambda d: d["kalman"].__setitem__("state", "jerks"), "state"),
    (lambda d: d["kalman"].__setitem__("gain", 1.0), "gain"),
    (lambda d: d["kalman"].__setitem__("pull", [0, 0, 0, 0, -1, 0, 0]), "pull"),
    (lambda d: d["kalman"].__setitem__("pull", [1.0, 2.0]), "pull"),
    (lambda d: d.__setitem__("family", "climber"), "family"),
])
def test_bad_configs_name_the_file_and_key(edit, key):
    data = KalmanConfig().to_dict()
    edit(data)
    with pytest.raises(ConfigError, match=rf"my\.toml: .*{key}"):
        KalmanConfig.from_dict(data, "my.toml")


def test_genes_are_positive_log_ranges_of_real_parameters():
    cfg = KalmanConfig()
    genes = {name: float(np.sqrt(lo * hi)) for name, lo, hi in KALMAN_GENES}
    assert all(0 < lo < hi for _, lo, hi in KALMAN_GENES)
    out = cfg.with_genes(genes)
    assert out.process[6] == genes["process_a7"] and out.measurement[2] == genes["measurement_hand"]
    with pytest.raises(ConfigError):
        cfg.with_genes({"nonsense": 1.0})


@pytest.mark.parametrize("side,changes,frames,tol", [
    ("left", {}, 20, 1e-6),
    ("right", {"state": "rates", "iterations": 1, "saturation": "drop"}, 5, 1e-7),
    ("left", {"pull": (0.0, 0.3, 0.0, 0.0, 50.0, 100.0, 400.0)}, 20, 1e-6),  # strong, to matter in 20 frames
])
def test_compiled_filter_equals_the_plain_reference(scenario, side, changes, frames, tol):
    # equal to rounding at the start; the filter's chaos grows the rounding differences later
    from evo.estimator.kalman import reference
    geometry = replace(scenario.geometry, side=side)
    obs = scenario.frames.observed[:frames].copy()
    if side == "right":
        obs[..., 1] *= -1.0
    cfg = replace(KalmanConfig(), **changes)
    t = scenario.frames.t[:frames]
    got = KalmanEstimator(cfg, geometry).run(t, obs)
    assert np.abs(got - reference.estimate(t, obs, cfg, geometry)).max() < tol
    assert np.abs(got - got[0]).max() > 0.01  # it moved: the comparison is not of constants


def test_same_bits_in_another_process(scenario):
    import hashlib
    import subprocess
    import sys

    code = ("import hashlib; from evo.estimator.kalman import KalmanConfig, KalmanEstimator; "
            "from evo.fitness.scenario import NoiseSpec, ScenarioSpec; "
            "sc = ScenarioSpec(seed=11, regime='medium', duration=8.0, noise=NoiseSpec(idle_noise=0.7)).simulate(); "
            "print(hashlib.sha256(KalmanEstimator(KalmanConfig(), sc.geometry)"
            ".run(sc.frames.t, sc.frames.observed).tobytes()).hexdigest())")
    root = Path(__file__).resolve().parent.parent  # -c puts the working folder first on sys.path
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=root).stdout.strip()
    here = KalmanEstimator(KalmanConfig(), scenario.geometry).run(scenario.frames.t, scenario.frames.observed)
    assert out == hashlib.sha256(here.tobytes()).hexdigest()


def test_a_climber_config_is_refused_by_name():
    root = Path(__file__).resolve().parent.parent
    with pytest.raises(ConfigError, match=r"best_export\.toml: family: not a kalman config"):
        load_kalman_config(root / "runs" / "all" / "best_export.toml")
