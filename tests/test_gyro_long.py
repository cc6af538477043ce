"""Gyros that stay right (issue 24 item 2): the heldout-long set and its seeds, the error per
minute after the calibration hold (evo/fitness/minutes.py) in evaluate, the scores without the
hold, and the gyro-bias states against a bias the hold did not take."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bench_scripts import load_bench  # tests/ is on the path (conftest)
from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.errors import ScenarioError
from evo.estimator.kalman import KalmanEstimator, load_kalman_config
from evo.fitness.metrics import frame_errors
from evo.fitness.minutes import (is_long, mean_minutes, mean_without_hold, minute_errors, minutes_note,
                                 without_hold)
from evo.fitness.scenario import REGIMES, ScenarioSpec
from evo.report.drift import heading_error
from evo.fitness.scenarios import (BENCH_LONG_SEED, HELDOUT_GYRO, HELDOUT_LONG_SEED, HELDOUT_NOISE, LONG_DURATION,
                                   MOCAP_SEED, TRAIN_GYRO, scenario_set, with_gyro)

ROOT = Path(__file__).resolve().parents[1]


# --- the set ---------------------------------------------------------------------------------

def test_heldout_long_seeds_are_disjoint_from_every_set():
    long_seeds = {s.seed for r in REGIMES for s in scenario_set("heldout-long", r, count=100)}
    assert len(long_seeds) == 100 * len(REGIMES)  # no two streams share a seed
    assert all(HELDOUT_LONG_SEED <= x < HELDOUT_LONG_SEED + 1000 for x in long_seeds)  # its own range
    others = set()
    for r in REGIMES:
        for name in ("train", "train-noisy", "heldout"):
            others |= {s.seed for s in scenario_set(name, r, count=100)}
        others |= {s.seed for s in scenario_set("train-live", r, count=100)}
    others |= {s.seed for s in scenario_set("sweep", count=100)}
    others |= set(range(MOCAP_SEED, MOCAP_SEED + 10_000))  # the mocap range
    assert not long_seeds & others
    bench = {BENCH_LONG_SEED + i for i in range(len(REGIMES))}
    assert not bench & (long_seeds | others)


def test_heldout_long_streams_and_their_gyro_twin():
    plain = scenario_set("heldout-long", "slow")
    gyro = scenario_set("heldout-long+gyro", "slow")
    assert [s.duration for s in plain] == [LONG_DURATION] * 3
    assert [s.label for s in gyro] == [f"heldout-long-slow-{i}+gyro" for i in range(3)]
    assert all(s.gyro == HELDOUT_GYRO and s.calibration == 1.0 for s in gyro)  # the bias walks
    assert all(s.noise == HELDOUT_NOISE for s in plain)
    assert len({s.geometry for s in plain}) == 3  # nominal, long and short arms in turn
    # --duration does not apply: the streams are 5 minutes after the hold
    assert scenario_set("heldout-long", "medium", duration=10.0)[0].duration == LONG_DURATION
    with pytest.raises(ScenarioError, match="at most 100"):
        scenario_set("heldout-long", "slow", count=101)


# --- per minute ------------------------------------------------------------------------------

def _stream(n: int = 41, dt: float = 0.25):
    t = np.arange(n) * dt
    truth = np.tile(np.array([0.1, 0.2, 0.0, 1.0, 0.0, 0.0, 0.0]), (n, 1))
    return t, truth


def test_minute_errors_of_a_tiny_stream():
    t, truth = _stream()  # 0 .. 10 s; "minutes" of 3 s after a 1-s hold: [1,4] [4,7] [7,10]
    est = truth.copy()
    est[t < 1.0, 0] += 1.0  # a big error in the hold: in no minute
    in_second = (t > 4.0) & (t <= 7.0)
    est[in_second, 3] += 0.3  # the elbow off in minute 2 only
    m = minute_errors(t, truth, est, DEFAULT_GEOMETRY, hold=1.0, minute=3.0)
    assert m.minutes == 3 and m.full == (True, True, True)
    expected = frame_errors(truth[in_second], est[in_second], DEFAULT_GEOMETRY)[1].mean()
    assert m.positions_mae[0] == 0.0 and m.positions_mae[2] == 0.0
    assert m.positions_mae[1] == pytest.approx(expected)
    assert m.positions_mae[1] > 0.01
    assert m.heading_mae[0] == 0.0 and m.heading_mae[2] == 0.0  # the minutes without error have none
    cols = mean_minutes([m, m])
    assert cols["minute_2_positions_mae"] == pytest.approx(expected) and "minute_4_positions_mae" not in cols


def test_minute_heading_and_partial_minute():
    t, truth = _stream(n=37)  # 0 .. 9 s: minute 3 is [7, 9], partial
    est = truth.copy()
    est[:, 0] += np.linspace(0.0, 0.5, len(t))  # the shoulder's a1 off, more and more
    m = minute_errors(t, truth, est, DEFAULT_GEOMETRY, hold=1.0, minute=3.0)
    assert m.full == (True, True, False) and m.spans[2] == pytest.approx(2.0)
    heading = heading_error(t, truth, est, DEFAULT_GEOMETRY).absolute
    assert m.heading_mae[0] == pytest.approx(heading[(t >= 1.0) & (t <= 4.0)].mean())
    assert 0.5 < m.heading_mae[0] < m.heading_mae[1] < m.heading_mae[2]
    note = minutes_note([m], ["s"])
    assert note is not None and "s (minute 3 partial: 2.0 s)" in note
    assert is_long([m])


def test_a_stream_too_short_for_minutes_says_so():
    t, truth = _stream(n=3)  # 0 .. 0.5 s, all of it inside a 1-s hold
    m = minute_errors(t, truth, truth, DEFAULT_GEOMETRY, hold=1.0, minute=3.0)
    assert m.minutes == 0 and not is_long([m])
    assert "no frame after its hold" in minutes_note([m], ["tiny"])
    h = without_hold(t, truth, truth, DEFAULT_GEOMETRY, 1.0)
    assert h.frames == 0 and math.isnan(mean_without_hold([h])["no_hold_positions_mae"])
    one = minute_errors(*_stream(n=9), _stream(n=9)[1], DEFAULT_GEOMETRY, hold=0.0, minute=3.0)
    assert one.minutes == 1 and one.full == (False,) and not is_long([one])  # what exists: a partial minute


def test_without_hold_leaves_the_hold_out():
    t, truth = _stream()
    est = truth.copy()
    est[t < 1.0, 3] += 0.5  # wrong only in the hold
    h = without_hold(t, truth, est, DEFAULT_GEOMETRY, 1.0)
    assert h.frames == int((t >= 1.0).sum()) and h.positions_mae == 0.0
    assert without_hold(t, truth, est, DEFAULT_GEOMETRY, 0.0).positions_mae > 0.0


def _evaluate(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "evo", "evaluate", "--baseline", "gravity", *args],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)


def test_evaluate_prints_minutes_on_long_streams_only():
    r = _evaluate("--scenarios", "heldout+gyro", "--regimes", "slow", "--count", "1", "--duration", "130")
    assert r.returncode == 0, r.stderr
    assert "per minute after the calibration hold" in r.stdout
    assert "min 2 m" in r.stdout and "min 3 deg" in r.stdout and "min 4 m" not in r.stdout
    assert "minute 3 partial: 9.0 s" in r.stdout  # 129 s after the 1-s hold
    assert "without the calibration hold (raw end-point MAE / mean heading error): gravity" in r.stdout
    short = _evaluate("--scenarios", "heldout", "--regimes", "slow", "--count", "1", "--duration", "5")
    assert short.returncode == 0, short.stderr
    assert "per minute" not in short.stdout and "without the calibration hold" not in short.stdout


def test_evaluate_on_heldout_long_gives_five_full_minutes():
    r = _evaluate("--scenarios", "heldout-long+gyro", "--regimes", "medium", "--count", "1")
    assert r.returncode == 0, r.stderr
    assert "== heldout-long+gyro / medium: 1 scenarios of 301 s ==" in r.stdout
    assert "min 5 m" in r.stdout and "min 6 m" not in r.stdout
    assert "partial" not in r.stdout  # 5 minutes after the 1-s hold, every one full


# --- bias states -----------------------------------------------------------------------------

def test_bias_states_take_a_bias_the_hold_did_not():
    """A 1 deg/s bias on every axis that appears after the hold (a unit warming up): the
    filter with gyro-bias states learns it; the same deviations without the states (and the
    shipped kalman-gyro.toml) integrate it into the heading. Seeded 61-s streams."""
    names = ("kalman-gyro", "kalman-gyro-bias-off", "kalman-gyro-bias")
    base, off, bias = (load_kalman_config(ROOT / f"runs/kalman-gyro/{n}.toml") for n in names)
    assert not base.gyro_bias and not off.gyro_bias and bias.gyro_bias
    assert replace(bias, gyro_bias=False, provenance=()) == off.without_provenance()  # only the states differ
    for seed in (21, 22, 23, 24):
        sc = with_gyro(ScenarioSpec(seed=seed, regime="slow", duration=61.0, noise=HELDOUT_NOISE),
                       TRAIN_GYRO).simulate()
        f = sc.frames
        g = f.gyro.copy()
        g[f.t >= 1.0] += math.radians(1.0)
        last = []
        for cfg in (base, off, bias):
            est = KalmanEstimator(cfg, sc.geometry).run(f.t, f.observed, g)
            last.append(minute_errors(f.t, f.angles, est, sc.geometry, 1.0, minute=20.0).positions_mae[-1])
        assert last[2] < 0.8 * last[1] and last[2] < 0.5 * last[0], (seed, last)


# --- compare ---------------------------------------------------------------------------------

def test_compare_gives_minutes_and_the_hold_only_where_they_apply():
    from evo.estimator import estimate
    from evo.report.compare import CompareSettings, compare
    from evo.report.contenders import gather
    from evo.report.gyros import hold_markdown, minutes_markdown
    from evo.report.markdown import report_markdown

    contenders = gather([], ROOT / "runs" / "handset")[:2]  # zeros, gravity
    settings = CompareSettings(sets=("heldout", "heldout+gyro"), regimes=("slow",), count=1, duration=125.0,
                               sweep=False, n_jobs=1)
    c = compare(contenders, settings)
    t = c.table.set_index(["set", "contender"])
    assert np.isnan(t.loc[("heldout", "gravity"), "no_hold_positions_mae"])  # no hold there
    scs = [s.simulate() for s in scenario_set("heldout+gyro", "slow", count=1, duration=125.0)]
    per = [minute_errors(sc.frames.t, sc.frames.angles, estimate("gravity", sc), sc.geometry, 1.0) for sc in scs]
    assert t.loc[("heldout+gyro", "gravity"), "minute_2_positions_mae"] == pytest.approx(
        np.mean([m.positions_mae[1] for m in per]))
    free = [without_hold(sc.frames.t, sc.frames.angles, estimate("gravity", sc), sc.geometry, 1.0) for sc in scs]
    assert t.loc[("heldout+gyro", "gravity"), "no_hold_positions_mae"] == pytest.approx(
        mean_without_hold(free)["no_hold_positions_mae"])
    text = minutes_markdown(c.table)
    assert "### heldout+gyro / slow" in text and "### heldout / slow" in text and "min 3 m" in text
    assert "heldout+gyro/slow without" in hold_markdown(c.table) and "heldout/slow" not in hold_markdown(c.table)
    report = report_markdown(c, {}, "evo compare", "today", "0")
    assert "## Long streams: error per minute" in report and "## With and without the calibration hold" in report
    assert "heldout-long's streams" not in report
    # 60-s streams without a hold: no such column, no such section
    short = compare(contenders, CompareSettings(sets=("heldout",), regimes=("slow",), count=1, duration=4.0,
                                                sweep=False, n_jobs=1))
    assert not any(col.startswith(("minute_", "no_hold_")) for col in short.table.columns)
    assert minutes_markdown(short.table) == "" and hold_markdown(short.table) == ""


# --- bad input -------------------------------------------------------------------------------

def test_a_config_taking_a_hold_on_streams_without_one_is_warned():
    r = _evaluate("--config", "runs/kalman-gyro/without-gyro.toml", "--no-baselines", "--scenarios", "heldout",
                  "--regimes", "slow", "--count", "1", "--duration", "3")
    assert r.returncode == 0, r.stderr
    assert "without-gyro takes the first 1 s of each stream as the calibration hold" in r.stderr
    assert "start moving at once: it starts from a wrong reference" in r.stderr
    ok = _evaluate("--config", "runs/kalman-gyro/without-gyro.toml", "--no-baselines", "--scenarios", "heldout+gyro",
                   "--regimes", "slow", "--count", "1", "--duration", "3")
    assert ok.returncode == 0 and "wrong reference" not in ok.stderr


def test_a_saturated_motionplus_rate_is_used_as_no_rate():
    """A rate at the fast range's rail (the true rate is at least that) is left out of the
    update exactly as a missing one; a stream without saturation is not changed."""
    from evo.arm.gyro import FAST_RAIL, MAX_COUNT, SLOW_MAX, ZERO_COUNT, rate_from_counts

    assert rate_from_counts(np.array([MAX_COUNT]), np.array([False]))[0] >= FAST_RAIL > 4 * SLOW_MAX
    cfg = load_kalman_config(ROOT / "runs/kalman-gyro/kalman-gyro.toml")
    sc = with_gyro(ScenarioSpec(seed=5, regime="fast", duration=6.0, noise=HELDOUT_NOISE), HELDOUT_GYRO).simulate()
    f = sc.frames
    est = KalmanEstimator(cfg, sc.geometry)
    railed, gap = f.gyro.copy(), f.gyro.copy()
    rows = (f.t > 3.0) & (f.t < 3.5)
    railed[rows, 2, 0] = rate_from_counts(np.array([MAX_COUNT]), np.array([False]))[0]
    railed[rows, 1, 2] = rate_from_counts(np.array([2 * ZERO_COUNT - MAX_COUNT]), np.array([False]))[0]
    gap[rows, 2, 0] = np.nan
    gap[rows, 1, 2] = np.nan
    a, b = est.run(f.t, f.observed, railed), est.run(f.t, f.observed, gap)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, est.run(f.t, f.observed, f.gyro))  # the rows mattered


# --- the search space ------------------------------------------------------------------------

def test_the_gyro_space_tunes_the_bias_states():
    from evo.errors import ConfigError
    from evo.estimator.kalman.config import KALMAN_GENES_WITH_GYRO
    from evo.estimator.kalman.space import KalmanSpace

    space = KalmanSpace.from_dict({"family": "kalman", "gyro": True, "gyro_bias": True,
                                   "ranges": {"gyro_bias_walk": [1e-4, 1e-2]}})
    names = space.genes.names
    assert "gyro_bias_init" in names and "gyro_bias_walk" in names
    genome = np.array([g.low for g in space.genes.genes])
    cfg = space.decode(genome)
    assert cfg.gyro and cfg.gyro_bias and cfg.gyro_bias_walk == pytest.approx(1e-4)
    np.testing.assert_allclose(space.encode(cfg), genome)
    assert space.to_dict()["gyro_bias"] is True and KalmanSpace.from_dict(space.to_dict()) == space
    assert "gyro_bias_init" not in KalmanSpace(gyro=True).genes.names  # off unless asked for
    with pytest.raises(ConfigError, match="needs gyro = true"):
        KalmanSpace.from_dict({"family": "kalman", "gyro_bias": True})
    with pytest.raises(ConfigError, match="unknown gene 'gyro_bias_walk'"):  # a file: named as unknown
        KalmanSpace.from_dict({"family": "kalman", "gyro": True, "ranges": {"gyro_bias_walk": [1e-4, 1e-2]}})
    with pytest.raises(ConfigError, match="gyro-bias genes belong"):
        KalmanSpace(ranges=(*KALMAN_GENES_WITH_GYRO, ("gyro_bias_walk", 1e-4, 1e-2)), gyro=True)


def test_the_bench_30_minute_stream_is_its_own():
    spec = load_bench("gyro_long").long_stream("slow", 30)[0]
    assert spec.duration == 30 * 60 + 1.0 and spec.calibration == 1.0 and spec.gyro == HELDOUT_GYRO
    assert spec.seed == BENCH_LONG_SEED + 2  # slow is regime index 2
    assert spec.seed not in {s.seed for r in REGIMES for s in scenario_set("heldout-long", r, count=100)}
