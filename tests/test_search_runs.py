"""Runs that last: a run killed with SIGKILL and resumed ends bit-identical to an
uninterrupted one; damaged checkpoints, foreign folders and other run formats are refused
with one clear message and nothing overwritten; export round-trips through load_config
and the Estimator (evo/search/run.py, evo/cli/evolve.py, evo/cli/export.py)."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from evo.cli import main
from evo.estimator import Estimator, load_config
from evo.fitness.fitness import score
from evo.fitness.scenarios import REGIMES, scenario_set
from evo.search.folder import RunFolder
from evo.search.settings import RunSettings, training_specs

SPACE_TOML = """format = 1
[weights]
low = 1e-6
high = 1e3
off = true
[exponents]
low = 0.25
high = 4.0
[components]
search = true
low = 0.01
high = 100.0
[dynamic]
alignment = "search"
[climber]
first_step = 6.283185307179586
halvings = 8
passes = 1
stateless = "search"
"""


def read_checkpoint(folder: Path) -> dict:
    return RunFolder(folder).read_checkpoint()


def evolve_args(runs: Path, name: str, space: Path, generations: int = 6, duration: float = 30.0) -> list[str]:
    return ["evolve", "--regime", "fast", "--name", name, "--generations", str(generations), "--population", "8",
            "--seed", "5", "--scenarios-count", "1", "--scenario-duration", str(duration), "--space", str(space),
            "--runs-dir", str(runs), "--n-jobs", "1", "--quiet"]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file() and p.name != ".lock"}


def history_without_time(path: Path) -> list[list[str]]:
    rows = list(csv.reader(path.open()))
    i = rows[0].index("elapsed_s")
    return [r[:i] + r[i + 1:] for r in rows]


@pytest.fixture(scope="module")
def space_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("space") / "space.toml"
    p.write_text(SPACE_TOML)
    return p


@pytest.fixture(scope="module")
def small_run(tmp_path_factory, space_file) -> Path:
    runs = tmp_path_factory.mktemp("runs")
    assert main(evolve_args(runs, "small", space_file, generations=3, duration=5.0)) == 0
    return runs / "small"


def test_sigkill_and_resume_is_bit_identical(tmp_path, space_file):
    ref_runs, cut_runs = tmp_path / "ref", tmp_path / "cut"
    cmd = [sys.executable, "-m", "evo.cli"]
    # The run killed part way: a real process, SIGKILL once generation 2 is checkpointed.
    proc = subprocess.Popen(cmd + evolve_args(cut_runs, "r", space_file), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    ckpt = cut_runs / "r" / "checkpoint.json"
    deadline = time.monotonic() + 120
    while True:
        assert proc.poll() is None, f"run ended before it could be killed: {proc.stderr.read().decode()}"
        assert time.monotonic() < deadline, "no checkpoint of generation 2 within 120 s"
        if ckpt.exists() and read_checkpoint(ckpt.parent)["generation"] >= 2:
            break
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    killed_at = read_checkpoint(ckpt.parent)["generation"]
    assert 2 <= killed_at < 6
    # The same run, uninterrupted.
    ref = subprocess.run(cmd + evolve_args(ref_runs, "r", space_file), capture_output=True, text=True)
    assert ref.returncode == 0, ref.stderr
    # Resume the killed one.
    res = subprocess.run(cmd + ["evolve", "--resume", str(cut_runs / "r"), "--quiet"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    a, b = ref_runs / "r", cut_runs / "r"
    for name in ("evaluations.csv", "hall_of_fame.csv", "best.toml", "settings.toml"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert history_without_time(a / "history.csv") == history_without_time(b / "history.csv")
    assert len(history_without_time(a / "history.csv")) == 7
    assert read_checkpoint(a)["strategy"]["rng"] == read_checkpoint(b)["strategy"]["rng"]


def test_run_folder_contents(small_run):
    hist = list(csv.DictReader((small_run / "history.csv").open()))
    assert list(hist[0]) == ["generation", "evaluations", "best", "mean", "median", "worst", "elapsed_s",
                             "best_so_far"]
    assert [int(r["generation"]) for r in hist] == [1, 2, 3]
    evals = list(csv.DictReader((small_run / "evaluations.csv").open()))
    per_generation = [sum(e["generation"] == r["generation"] for e in evals) for r in hist]
    assert [int(r["evaluations"]) for r in hist] == list(np.cumsum(per_generation)) and per_generation[0] == 8
    assert len(evals) == sum(per_generation) and "positions_mae" in evals[0] and "group_fast" in evals[0]
    best = min(float(r["score"]) for r in evals)
    assert float(hist[-1]["best_so_far"]) == best
    for r in hist:
        gen = [float(e["score"]) for e in evals if e["generation"] == r["generation"]]
        assert float(r["best"]) == min(gen) and float(r["worst"]) == max(gen)
    hall = list(csv.DictReader((small_run / "hall_of_fame.csv").open()))
    assert float(hall[0]["score"]) == best
    settings = (small_run / "settings.toml").read_text()
    assert "run_format = 2" in settings and "evo_version" in settings
    load_config(small_run / "best.toml")


def test_truncated_or_corrupt_checkpoint_is_refused(small_run, tmp_path, capsys):
    import shutil
    for damage, message in (("truncate", "truncated"), ("flip", "checksum mismatch"), ("empty", "not an evo checkpoint")):
        folder = tmp_path / damage
        shutil.copytree(small_run, folder)
        ck = folder / "checkpoint.json"
        data = ck.read_bytes()
        if damage == "truncate":
            ck.write_bytes(data[: len(data) // 2])
        elif damage == "flip":
            ck.write_bytes(data[:-10] + bytes([data[-10] ^ 0xFF]) + data[-9:])
        else:
            ck.write_bytes(b"")
        before = snapshot(folder)
        assert main(["evolve", "--resume", str(folder), "--generations", "5", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert message in err
        assert snapshot(folder) == before


def test_resume_of_a_folder_that_is_not_a_run(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("hello")
    before = snapshot(tmp_path)
    assert main(["evolve", "--resume", str(tmp_path)]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    assert main(["evolve", "--resume", str(tmp_path / "missing")]) == 2
    assert "no such run folder" in capsys.readouterr().err


def test_resume_of_another_run_format(small_run, tmp_path, capsys):
    import shutil
    folder = tmp_path / "old"
    shutil.copytree(small_run, folder)
    s = folder / "settings.toml"
    s.write_text(s.read_text().replace("run_format = 2", "run_format = 99"))
    before = snapshot(folder)
    assert main(["evolve", "--resume", str(folder), "--generations", "5"]) == 2
    err = capsys.readouterr().err
    assert "run format 99" in err and "reads run format 2" in err
    assert snapshot(folder) == before


def test_existing_name_is_not_overwritten(small_run, space_file, capsys):
    before = snapshot(small_run)
    assert main(evolve_args(small_run.parent, "small", space_file)) == 2
    assert "already exists" in capsys.readouterr().err
    assert snapshot(small_run) == before


def test_resume_refuses_changing_what_results_depend_on(small_run, capsys):
    before = snapshot(small_run)
    assert main(["evolve", "--resume", str(small_run), "--seed", "9"]) == 2
    assert "--seed cannot change on --resume" in capsys.readouterr().err
    assert snapshot(small_run) == before


def test_resume_extends_a_finished_run(small_run, tmp_path):
    import shutil
    folder = tmp_path / "more"
    shutil.copytree(small_run, folder)
    assert main(["evolve", "--resume", str(folder), "--generations", "4", "--quiet"]) == 0
    assert len(list(csv.reader((folder / "history.csv").open()))) == 1 + 4
    assert read_checkpoint(folder)["generation"] == 4


@pytest.mark.parametrize("args, message", [
    (["--regime", "superfast"], "unknown regime 'superfast'"),
    (["--scenarios", "nope"], "unknown scenario set 'nope'"),
    (["--scenarios", "heldout"], "is for judging, not training"),
    (["--aggregate", "median"], "aggregate must be one of"),
    (["--objective", "speed"], "objective must look like"),
])
def test_bad_run_settings_give_one_clear_message(tmp_path, capsys, args, message):
    assert main(["evolve", "--name", "x", "--runs-dir", str(tmp_path), *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_train_and_heldout_sets_are_disjoint():
    for regime in REGIMES:
        train = scenario_set("train", regime, count=5)
        held = scenario_set("heldout", regime, count=5)
        assert not {s.seed for s in train} & {s.seed for s in held}
        assert not {s.key() for s in train} & {s.key() for s in held}
    specs = training_specs(RunSettings(name="a", regime="all", scenarios_count=2))
    assert [s.regime for s in specs] == ["fast"] * 2 + ["medium"] * 2 + ["slow"] * 2
    assert all(s.name.startswith("train-") for s in specs)
    for regime in REGIMES:
        noisy = scenario_set("train-noisy", regime, count=5)
        assert not {s.seed for s in noisy} & {s.seed for s in scenario_set("heldout", regime, count=5)}
        assert not {s.seed for s in noisy} & {s.seed for s in scenario_set("train", regime, count=5)}


def test_mocap_clips_can_be_the_training_set(tmp_path, space_file):
    specs = training_specs(RunSettings(name="m", regime="all", scenario_set="mocap"))
    assert {s.group for s in specs} == {"mocap"} and len(specs) == 6  # every clip arm, once
    args = ["evolve", "--name", "m", "--runs-dir", str(tmp_path), "--scenarios", "mocap", "--generations", "1",
            "--population", "4", "--space", str(space_file), "--n-jobs", "1", "--quiet"]
    assert main(args) == 0
    cfg = load_config(tmp_path / "m" / "best.toml")
    assert np.isfinite(score(cfg, [s.simulate() for s in specs[:1]]).score)


def test_export_round_trips_through_load_config_and_estimator(small_run, tmp_path):
    out = tmp_path / "best.toml"
    assert main(["export", str(small_run), "-o", str(out)]) == 0
    config = load_config(out)
    prov = dict(config.provenance)
    assert prov["run"] == "small" and prov["rank"] == "1" and prov["regimes"] == "fast"
    assert prov["objective"] == "positions_mae" and "date" in prov and "git_commit" in prov
    assert config.without_provenance() == load_config(small_run / "best.toml").without_provenance()
    # the exported config scores what the run said, on the run's own training scenarios
    settings = RunSettings(name="small", regime="fast", scenarios_count=1, scenario_duration=5.0)
    scenarios = [s.simulate() for s in training_specs(settings)]
    assert score(config, scenarios).score == float(prov["score"])
    sc = scenarios[0]
    angles = Estimator(config, sc.geometry).run(sc.frames.t, sc.frames.observed)
    assert angles.shape == (len(sc), 7) and np.all(np.isfinite(angles))
    # rank 2 differs, an unknown rank is refused
    assert main(["export", str(small_run), "--rank", "2", "-o", str(tmp_path / "second.toml")]) == 0
    assert float(dict(load_config(tmp_path / "second.toml").provenance)["score"]) >= float(prov["score"])
    assert main(["export", str(small_run), "--rank", "999", "-o", str(tmp_path / "x.toml")]) == 2
    assert not (tmp_path / "x.toml").exists()


def _run_on_a_terminal(args: list[str]) -> bytes:
    """stderr of ``python -m evo.cli ARGS`` when stderr is a (pseudo) terminal."""
    import fcntl
    import pty
    import struct
    import termios
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    proc = subprocess.Popen([sys.executable, "-m", "evo.cli", *args], stderr=slave, stdout=subprocess.DEVNULL)
    proc.wait(timeout=120)
    os.close(slave)
    data = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        data += chunk
    os.close(master)
    assert proc.returncode == 0, data.decode(errors="replace")
    return data


def test_progress_bar_on_a_terminal_only(tmp_path, space_file):
    args = evolve_args(tmp_path, "bar", space_file, generations=2, duration=3.0)
    shown = _run_on_a_terminal([a for a in args if a != "--quiet"])
    assert b"2/2" in shown and b"best=" in shown and b"gen/s" in shown
    args[args.index("bar")] = "quiet"
    assert b"gen/s" not in _run_on_a_terminal(args)
