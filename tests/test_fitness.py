"""Metrics, frames files and the fitness function (SPEC §6)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from evo.arm import ArmGeometry
from evo.errors import ConfigError, FramesError, ScenarioError
from evo.estimator import ClimberEstimatorConfig
from evo.fitness import Fitness, Objective, metrics_table, read_frames, scenario_set, wrap_angle, write_frames
from evo.fitness.frames import frames_from_table
from evo.fitness.metrics import QUANTITIES, error_sums
from evo.fitness.scenario import ScenarioSpec
from evo.fitness.scenarios import SETS


@given(st.floats(-50, 50))
def test_wrap_angle_lands_in_half_open_interval(d):
    w = float(wrap_angle(d))
    assert -np.pi < w <= np.pi
    assert np.isclose(np.cos(w), np.cos(d), atol=1e-9) and np.isclose(np.sin(w), np.sin(d), atol=1e-9)


def test_wrap_angle_edges():
    assert wrap_angle(np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert wrap_angle(2 * np.pi) == pytest.approx(0.0, abs=1e-15)


def test_metrics_of_known_errors():
    geom = ArmGeometry()
    truth = np.zeros((4, 7))
    est = truth.copy()
    est[:, 3] = [0.1, -0.1, 0.3, 2 * np.pi]  # the last is no error at all
    table = metrics_table(truth, est, geom)
    assert list(table.index) == list(QUANTITIES)
    assert table.loc["a4", "mae"] == pytest.approx(0.5 / 4)
    assert table.loc["a4", "mse"] == pytest.approx((0.01 + 0.01 + 0.09) / 4)
    assert table.loc["a1", "mae"] == 0 and table.loc["elbow", "mae"] == 0
    assert table.loc["angles", "mae"] == pytest.approx(0.5 / 4 / 7)
    assert table.loc["wrist", "mae"] > 0 and table.loc["tip", "mae"] > table.loc["wrist", "mae"]
    perfect = metrics_table(truth, truth, geom)
    assert (perfect[["mae", "mse"]].to_numpy() == 0).all()


def test_error_sums_combine_exactly():
    geom, rng = ArmGeometry(), np.random.default_rng(0)
    a, b = rng.normal(size=(50, 7)), rng.normal(size=(50, 7))
    whole = error_sums(a, b, geom)
    parts = error_sums(a[:20], b[:20], geom) + error_sums(a[20:], b[20:], geom)
    np.testing.assert_allclose(whole.abs_sum, parts.abs_sum)
    assert whole.frames == parts.frames == 50


def test_fitness_simulates_once_and_scores(monkeypatch):
    calls = []
    specs = [ScenarioSpec(seed=s, regime=r, duration=3.0) for s, r in ((1, "slow"), (2, "fast"))]
    import evo.fitness.scenario as scenario_mod
    real = scenario_mod.simulate
    monkeypatch.setattr(scenario_mod, "simulate", lambda spec: calls.append(spec) or real(spec))
    fit = Fitness(specs)
    r1 = fit.evaluate(ClimberEstimatorConfig())
    r2 = fit.evaluate(ClimberEstimatorConfig())
    assert len(calls) == 2
    assert r1.score == r2.score
    assert set(r1.groups) == {"slow", "fast"}
    assert r1.score == pytest.approx(np.mean(list(r1.groups.values())))
    assert r1.breakdown["positions_mae"] > 0 and set(r1.scenarios) == {s.label for s in specs}
    worst = Fitness(specs, aggregate="worst").evaluate(ClimberEstimatorConfig())
    assert worst.score == pytest.approx(max(r1.groups.values()))
    zeros = fit.baseline("zeros")
    assert zeros.score != r1.score


def test_objectives():
    assert Objective.parse("tip_mse") == Objective("tip", "mse")
    for bad in ("tip", "knee_mae", "tip_max"):
        with pytest.raises(ConfigError):
            Objective.parse(bad)
    with pytest.raises(ConfigError):
        Fitness([])


def test_scenario_sets_are_disjoint_and_named():
    for regime in ("fast", "medium", "slow", "all"):
        train = {s.seed for s in scenario_set("train", regime)}
        held = {s.seed for s in scenario_set("heldout", regime)}
        assert not train & held
    sweep = scenario_set("sweep", count=1)
    assert sorted({s.movement_time for s in sweep})[0] == 0.25
    assert "train" in SETS
    with pytest.raises(ScenarioError, match="unknown scenario set"):
        scenario_set("nope")
    with pytest.raises(ScenarioError, match="unknown regime"):
        scenario_set("train", "warp")


# --- frames files --------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_frames_round_trip(tmp_path, short_scenario, suffix):
    path = tmp_path / f"f{suffix}"
    write_frames(short_scenario.frames, path)
    back = read_frames(path)
    np.testing.assert_array_equal(back.t, short_scenario.frames.t)
    np.testing.assert_array_equal(back.observed, short_scenario.frames.observed)
    np.testing.assert_array_equal(back.counts, short_scenario.frames.counts)
    np.testing.assert_array_equal(back.angles, short_scenario.frames.angles)


def test_bad_frames_name_the_column_or_row(tmp_path, short_scenario):
    df = short_scenario.frames.to_frame()
    with pytest.raises(FramesError, match="missing column t"):
        frames_from_table(df.drop(columns="t"), "x.csv")
    with pytest.raises(FramesError, match="missing column.*o2y"):
        frames_from_table(df.drop(columns="o2y"), "x.csv")
    bad = df.copy()
    bad.loc[5, "o1z"] = np.nan
    with pytest.raises(FramesError, match="row 6, column o1z"):
        frames_from_table(bad, "x.csv")
    bad = df.copy()
    bad.loc[9, "t"] = bad.loc[8, "t"]
    with pytest.raises(FramesError, match="row 10, column t: times must increase"):
        frames_from_table(bad, "x.csv")
    only_counts = df[["t"] + [c for c in df.columns if c.startswith("c")]].copy()
    only_counts = only_counts.astype({"c3x": int})
    only_counts.loc[3, "c3x"] = 300
    with pytest.raises(FramesError, match="row 4, column c3x"):
        frames_from_table(only_counts, "x.csv")
    with pytest.raises(FramesError, match="no such file"):
        read_frames(tmp_path / "none.parquet")
    junk = tmp_path / "junk.parquet"
    junk.write_text("not parquet")
    with pytest.raises(FramesError, match="junk.parquet: cannot read"):
        read_frames(junk)


def test_counts_only_frames_are_dequantised(short_scenario):
    df = short_scenario.frames.to_frame()
    only_counts = df[["t"] + [c for c in df.columns if c.startswith("c")]]
    frames = frames_from_table(only_counts)
    np.testing.assert_allclose(frames.observed, short_scenario.frames.observed)
    assert isinstance(df, pd.DataFrame)
