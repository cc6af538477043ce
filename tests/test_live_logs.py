"""Logs as a scenario set, the live-like simulator noise (train-live), and the live and
replay commands with virtual units."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from evo.cli import main
from evo.errors import EvoError
from evo.fitness.fitness import Fitness
from evo.fitness.scenario import ScenarioSpec
from evo.fitness.scenarios import TRAIN_NOISE, scenario_set
from evo.live.errors import LiveError
from evo.live.logs import LiveSpec, LogSpec, live_frames

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "runs/all/best_export.toml")


@pytest.fixture(scope="module")
def logs_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    take = d / "take1"
    assert main(["record", "-o", str(take), "--virtual", "sim:medium:4", "--sim-clock", "--duration", "8",
                 "--faults", "acceptance", "--quiet"]) == 0
    (d / "not-a-session").mkdir()
    return d


def test_align_save_then_logs_set(logs_dir, capsys, tmp_path):
    take = logs_dir / "take1"
    # the truth of the virtual take (sim:medium:4 plays an 8 s scenario): its angles as a CSV, as a mocap
    # export would give them
    sc = ScenarioSpec(seed=4, regime="medium", duration=8.0, dt=0.01).simulate()
    truth = tmp_path / "truth.csv"
    pd.DataFrame({"t": sc.frames.t, **{f"a{i + 1}": sc.frames.angles[:, i] for i in range(7)}}).to_csv(truth, index=False)
    with pytest.raises(LiveError, match="no registration align.json"):
        LogSpec(str(take)).simulate()
    assert main(["align", str(take), str(truth), "--config", CONFIG, "--save"]) == 0
    assert "wrote the registration" in capsys.readouterr().out
    specs = scenario_set("logs", folder=str(logs_dir))
    assert [s.label for s in specs] == ["log-take1"] and specs[0].group == "logs"
    scen = specs[0].simulate()
    assert scen.frames.angles is not None and len(scen) > 150
    # frames are on the truth clock and the angles are the truth's at those times
    assert np.allclose(scen.frames.angles[10], _truth_at(sc, scen.frames.t[10]), atol=2e-3)
    from evo.estimator import load_config

    res = Fitness(specs).evaluate(load_config(CONFIG))
    assert 0 < res.score < 1.0
    assert main(["evaluate", "--scenarios", "logs", "--logs-dir", str(logs_dir), "--config", CONFIG]) == 0
    assert "== logs / pooled: 1 sessions" in capsys.readouterr().out
    assert specs[0].key() == LogSpec(str(take), name="x").key()


def _truth_at(sc, t):
    return np.array([np.interp(t, sc.frames.t, sc.frames.angles[:, i]) for i in range(7)])


def test_logs_set_needs_a_folder(tmp_path):
    with pytest.raises(EvoError, match="--logs-dir"):
        scenario_set("logs")
    with pytest.raises(EvoError, match="no registered session"):
        scenario_set("logs", folder=str(tmp_path))


def test_live_like_frames():
    base = ScenarioSpec(seed=11, regime="slow", duration=20.0, noise=TRAIN_NOISE)
    frames, truth = live_frames(base, 0.03, seed=3)
    again, _ = live_frames(base, 0.03, seed=3)
    assert np.array_equal(frames.observed, again.observed) and np.array_equal(frames.t, again.t)  # same bits
    dt = np.diff(frames.t)
    assert 0.02 < dt.min() < dt.max() < 0.045 and abs(dt.mean() - 0.03) < 1e-3  # true intervals, not the nominal tick
    # the readings are the truth's, within 10-bit steps, idle noise and up to one sample (10 ms) of staleness
    exact = truth.readings(frames.t)
    err = np.abs(frames.observed - exact)
    assert np.median(err) < 0.3 and np.percentile(err, 99) < 5.0
    # and they are not the simulator's own 8-bit frames
    assert not np.allclose(frames.observed[:50], base.simulate().frames.observed[:50])


def test_train_live_set_trains():
    specs = scenario_set("train-live", "slow", count=2, duration=5.0)
    assert all(isinstance(s, LiveSpec) for s in specs)
    assert [s.label for s in specs] == ["train-live-slow-0", "train-live-slow-1"] and specs[0].group == "slow"
    assert specs[0].key() != specs[1].key()
    from evo.estimator import load_config

    f = Fitness(specs)
    assert f.evaluate(load_config(CONFIG)).score == f.evaluate(load_config(CONFIG)).score


def test_live_command_with_virtual_units(capsys):
    assert main(["live", "--config", CONFIG, "--virtual", "sim:slow", "--duration", "2", "--sim-clock"]) == 0
    out = capsys.readouterr().out
    assert "run=all" in out  # the exported config's provenance
    poses = [l for l in out.splitlines() if l.startswith("t ")]
    assert len(poses) >= 3 and "a7" in poses[0]
    n = int(out.split(" estimates;")[0].split()[-1])
    assert 60 <= n <= 67  # one estimate per 30 ms tick


def test_replay_command(logs_dir, tmp_path, capsys):
    out = tmp_path / "angles.csv"
    assert main(["replay", str(logs_dir / "take1"), "--config", CONFIG, "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "run=all" in text and "gap: hand" in text  # the unplug is a reported gap
    df = pd.read_csv(out)
    assert list(df.columns) == ["t", "a1", "a2", "a3", "a4", "a5", "a6", "a7"] and len(df) > 200
    assert main(["align", str(logs_dir / "take1"), "--config", CONFIG]) == 0  # no truth: the reading residual
    text = capsys.readouterr().out
    assert "no truth: reading residual" in text and "hand" in text.split("reading residual")[-1]
