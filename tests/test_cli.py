"""The simulate / estimate / evaluate commands, as a user runs them."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import numpy as np
import pytest

from evo.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_simulate_estimate_pipeline(tmp_path, capsys):
    frames = tmp_path / "f.parquet"
    assert main(["simulate", "--regime", "slow", "--seed", "3", "--duration", "4", "--idle-noise", "1", "-o", str(frames)]) == 0
    df = pd.read_parquet(frames)
    assert len(df) == 134 and {"t", "a1", "dda7", "r3z", "c1x", "o2y"} <= set(df.columns)
    out = tmp_path / "est.csv"
    assert main(["estimate", str(frames), "--config", str(ROOT / "runs/handset/static_smooth.toml"), "-o", str(out)]) == 0
    est = pd.read_csv(out)
    assert list(est.columns) == ["t", "a1", "a2", "a3", "a4", "a5", "a6", "a7"] and len(est) == 134
    text = capsys.readouterr().out
    assert "positions" in text and "mae" in text


def test_evaluate_prints_every_regime_and_both_baselines(capsys, tmp_path):
    out = tmp_path / "table.md"
    code = main(["evaluate", "--config", str(ROOT / "runs/handset/thesis_initial.toml"), "--regimes", "slow,fast",
                 "--count", "1", "--duration", "4", "-o", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    for needle in ("== train / slow", "== train / fast", "thesis_initial mae", "zeros mse", "gravity mae", "tip", "a7"):
        assert needle in text
    assert out.read_text().count("thesis_initial") == 2 * (12 + 15)  # 12 raw + 3 alignments x 5 heading-aligned
    assert "positions_mae aligned" in text and "heading_mae deg" in text


@pytest.mark.parametrize("argv, message", [
    (["estimate", "missing.parquet", "--config", "runs/handset/base.toml", "-o", "x.csv"], "missing.parquet: no such file"),
    (["evaluate", "--config", "nothere.toml"], "nothere.toml: no such config file"),
    (["evaluate", "--config", "runs/handset/base.toml", "--regimes", "warp"], "unknown regime 'warp'"),
    (["evaluate", "--baseline", "zeros", "--scenarios", "moon"], "unknown scenario set 'moon'"),
    (["simulate", "--duration", "-3", "-o", "x.csv"], "duration must be"),
    (["simulate", "-o", "x.txt"], "must end in .parquet or .csv"),
])
def test_user_errors_are_one_line_without_traceback(argv, message, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    proc = subprocess.run([sys.executable, "-m", "evo.cli", *argv], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_bad_config_file_names_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "runs/handset/base.toml").read_text().replace("[static]\n", "[static]\nshine = 1\n"))
    proc = subprocess.run([sys.executable, "-m", "evo.cli", "evaluate", "--config", str(bad)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "[static] unknown key 'shine'" in proc.stderr and str(bad) in proc.stderr


def test_bad_flags_and_help():
    proc = subprocess.run([sys.executable, "-m", "evo.cli", "simulate", "--regime", "warp", "-o", "x.csv"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr
    for cmd in ("simulate", "estimate", "evaluate"):
        h = subprocess.run([sys.executable, "-m", "evo.cli", cmd, "--help"], capture_output=True, text=True)
        assert h.returncode == 0 and "Example" in h.stdout


def test_the_quickstarts_compile_step_compiles_the_bank_loop_its_evolution_runs():
    """The compile step's bank (started in the calibration pose) must type run_bank exactly as
    the evolution's candidates do, or the first generation compiles it a second time."""
    from evo import api
    from evo.cli.quickstart import _compile_part
    from evo.estimator.kalman import bank
    from evo.estimator.kalman.space import KalmanSpace

    _compile_part("bank")
    typed = list(bank.run_bank.signatures)
    assert typed  # it ran the bank's loop, not only the calibration pose
    space = KalmanSpace(bank=True)
    for genome in [*space.seeds(), space.genes.from_unit(np.full(space.genes.dim, 0.9))]:  # a seed, a far corner
        api.estimate(space.decode(genome), api.simulate("fast", duration=3.0, seed=5))
    assert list(bank.run_bank.signatures) == typed


TAIL_PROBE = """
from numba.core import event
compiled = []
class Seen(event.Listener):
    def on_start(self, ev):
        f = ev.data["dispatcher"].py_func
        if f.__module__.startswith("evo."):  # numba's own overloads compile in every process
            compiled.append(f.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Seen())
from evo.cli.quickstart import _compile_part
_compile_part(PART)
print(sorted(set(compiled)))
"""


@pytest.mark.slow
def test_the_bank_compile_finds_the_tail_in_the_cache(tmp_path):
    """With numba's cache empty, a process that compiled the tail (compile_tail) leaves the
    bank's compile nothing of it to compile: the types match the ones run_bank calls them with,
    or the quickstart's split compile saves nothing (about 50 s)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def compiled(part):
        proc = subprocess.run([sys.executable, "-c", TAIL_PROBE.replace("PART", repr(part))], env=env,
                              capture_output=True, text=True, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr
        return set(ast.literal_eval(proc.stdout.strip().splitlines()[-1]))

    tail = compiled("tail")
    assert {"static_solve", "_solve", "solve_axes", "to_z", "readings"} <= tail
    in_bank = compiled("bank")
    assert "run_bank" in in_bank and "observe" in in_bank  # compiled afresh: not in the cache
    assert not tail & in_bank, tail & in_bank


def test_quickstart_evolves_exports_and_reports(tmp_path, capsys):
    from evo.estimator import ClimberEstimatorConfig, load_config
    from evo.estimator.kalman import KalmanConfig

    out = tmp_path / "qs"
    args = ["quickstart", "--out", str(out), "--generations", "1", "--population", "4", "--duration", "4",
            "--n-jobs", "1"]
    assert main(args) == 0
    said = capsys.readouterr()
    # it says what it is about to do and how long it should take, then talks as it goes
    assert "evo quickstart: evolving the Kalman filter with its hypothesis bank for 1 generations" in said.out
    assert "Expected: about" in said.out and "(evolve: " in said.out and "quickstart done in" in said.out
    assert "run: generation 1/1, best so far" in said.err  # no terminal here: a line per generation
    cfg = load_config(out / "tuned.toml")
    assert dict(cfg.provenance)["run"] == "run"
    # the default family is the better one on the held-out sets: kalman with its bank
    assert isinstance(cfg, KalmanConfig) and cfg.hypotheses > 1
    report = (out / "report" / "report.md").read_text()
    assert "run" in report and "H1" in report and (out / "report" / "compare.csv").stat().st_size > 0
    assert main([*args, "--estimator", "climber"]) == 0  # a re-run replaces its own folder
    assert isinstance(load_config(out / "tuned.toml"), ClimberEstimatorConfig) and not (out / "space.toml").exists()
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    assert main(["quickstart", "--out", str(foreign)]) == 2
    assert (foreign / "notes.txt").read_text() == "keep me"
