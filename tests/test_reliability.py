"""Bad input and faults (docs/reliability.md): each case an adversarial user found ends in one
line with exit code 2 (or a correct exit 0), and a refused command changes no file of the
user's. One test per class of failure; the fuzz suite (tests/test_fuzz.py) covers the rest."""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from evo.cli import main
from evo.search.folder import RunFolder

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).parent / "fixtures" / "runs"
SPACE = FIXTURES / "space.toml"


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".lock"}


def one_line(capsys) -> str:
    """The command's error: one line (after any progress lines of its own), no traceback."""
    err = capsys.readouterr().err
    lines = [l for l in err.splitlines() if not l.startswith(("evo compare: scor", "evo compare: scored"))]
    assert len(lines) == 1 and "error:" in lines[0] and "Traceback" not in err, err
    return lines[0]


def small(runs: Path, name: str, *extra: str) -> list[str]:
    return ["evolve", "--regime", "fast", "--name", name, "--generations", "2", "--population", "4",
            "--scenarios-count", "1", "--scenario-duration", "2", "--space", str(SPACE), "--runs-dir", str(runs),
            "--n-jobs", "1", "--quiet", *extra]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("runs")
    assert main(small(d, "a")) == 0
    assert main([*small(d, "b")[:2], "slow", *small(d, "b")[3:]]) == 0
    return d


def copy_run(runs: Path, name: str, tmp_path: Path) -> Path:
    dst = tmp_path / name
    shutil.copytree(runs / name, dst)
    return dst


# --- run folders ------------------------------------------------------------------------

def test_another_runs_checkpoint_is_refused_before_anything_changes(runs, tmp_path, capsys):
    a = copy_run(runs, "a", tmp_path)
    shutil.copy(runs / "b" / "checkpoint.json", a / "checkpoint.json")
    before = snapshot(a)
    assert main(["evolve", "--resume", str(a), "--generations", "3", "--quiet"]) == 2
    assert "another run's checkpoint" in one_line(capsys)
    assert snapshot(a) == before


def test_an_edited_csv_is_refused_before_anything_is_truncated(runs, tmp_path, capsys):
    a = copy_run(runs, "a", tmp_path)
    h = (a / "history.csv").read_text()
    (a / "history.csv").write_text(h.replace(",", ";", 1))
    before = snapshot(a)
    assert main(["evolve", "--resume", str(a), "--generations", "3", "--quiet"]) == 2
    assert "not those its checkpoint recorded" in one_line(capsys)
    assert snapshot(a) == before


def test_hand_edited_result_settings_are_refused(runs, tmp_path, capsys):
    a = copy_run(runs, "a", tmp_path)
    s = a / "settings.toml"
    s.write_text(s.read_text().replace('regime = "fast"', 'regime = "medium"'))
    before = snapshot(a)
    assert main(["evolve", "--resume", str(a), "--generations", "3", "--quiet"]) == 2
    assert "other settings" in one_line(capsys)
    assert snapshot(a) == before


def test_a_refused_resume_records_none_of_its_flags(runs, tmp_path, capsys):
    a = copy_run(runs, "a", tmp_path)
    before = snapshot(a)
    assert main(["evolve", "--resume", str(a), "--scheduler", "tcp://127.0.0.1:9", "--quiet"]) == 2
    assert "--scheduler needs --backend dask" in one_line(capsys)
    with RunFolder(a).lock():  # another process runs it
        assert main(["evolve", "--resume", str(a), "--generations", "20", "--quiet"]) == 2
    assert "another evo process" in one_line(capsys)
    assert snapshot(a) == before


@pytest.mark.parametrize("args, needle", [
    (["--strategy", "ga", "--elite", "4"], "elite (4) must be smaller than population (4)"),
    (["--seed", str(2**63)], "seed must be an integer"),
])
def test_a_refused_new_run_leaves_no_folder(tmp_path, capsys, args, needle):
    assert main(small(tmp_path, "x", *args)) == 2
    assert needle in one_line(capsys)
    assert not (tmp_path / "x").exists()
    assert main(small(tmp_path, "x")) == 0  # and the name is still free


def test_runs_dir_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(small(f, "x")) == 2
    assert "not a folder" in one_line(capsys)


@pytest.mark.parametrize("damage, needle", [
    ("folder", "is a folder"), ("missing", "missing"), ("link", "symbolic link"),
])
def test_resume_with_a_damaged_folder(runs, tmp_path, capsys, damage, needle):
    a = copy_run(runs, "a", tmp_path)
    (a / "evaluations.csv").unlink()
    if damage == "folder":
        (a / "evaluations.csv").mkdir()
    if damage == "link":
        (a / ".lock").unlink(missing_ok=True)
        (a / ".lock").symlink_to(tmp_path / "elsewhere")
        shutil.copy(runs / "a" / "evaluations.csv", a / "evaluations.csv")
    assert main(["evolve", "--resume", str(a), "--generations", "3", "--quiet"]) == 2
    assert needle in one_line(capsys)
    assert not (tmp_path / "elsewhere").exists()


@pytest.mark.parametrize("mutate, needle", [
    (lambda rows: rows[1].__setitem__(1, "nan"), "not a valid hall-of-fame row"),
    (lambda rows: rows[1].append("7"), "fields, the header has"),
    (lambda rows: rows[1].__setitem__(2, "1.5"), "line 2"),
])
def test_export_refuses_a_damaged_hall_of_fame(runs, tmp_path, capsys, mutate, needle):
    import csv

    a = copy_run(runs, "a", tmp_path)
    rows = list(csv.reader((a / "hall_of_fame.csv").open()))
    mutate(rows)
    with (a / "hall_of_fame.csv").open("w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)
    assert main(["export", str(a), "-o", str(tmp_path / "out.toml")]) == 2
    assert needle in one_line(capsys)
    assert not (tmp_path / "out.toml").exists()


def test_a_sweep_run_names_its_set_not_a_regime(tmp_path):
    args = small(tmp_path, "sw", "--scenarios", "sweep")
    args[args.index("--scenario-duration") + 1] = "1"
    assert main(args) == 0
    assert main(["export", str(tmp_path / "sw"), "-o", str(tmp_path / "sw.toml")]) == 0
    assert 'regimes = "sweep"' in (tmp_path / "sw.toml").read_text()


# --- commands ---------------------------------------------------------------------------

def test_quickstart_checks_its_flags_before_replacing_its_folder(tmp_path, capsys, monkeypatch):
    out = tmp_path / "qs"
    out.mkdir()
    (out / ".evo-quickstart").write_text("made by evo quickstart\n")
    (out / "tuned.toml").write_text("old result\n")
    before = snapshot(out)
    assert main(["quickstart", "--out", str(out), "--population", "1"]) == 2
    assert "population" in one_line(capsys)
    assert snapshot(out) == before
    link = tmp_path / "link"
    link.symlink_to(out)
    assert main(["quickstart", "--out", str(link)]) == 2
    assert "symbolic link" in one_line(capsys)


def test_estimate_refuses_to_overwrite_its_input(tmp_path, capsys):
    frames = tmp_path / "in.csv"
    assert main(["simulate", "--duration", "1", "-o", str(frames)]) == 0
    capsys.readouterr()
    before = frames.read_bytes()
    assert main(["estimate", str(frames), "--baseline", "zeros", "-o", str(frames)]) == 2
    assert "also an input" in one_line(capsys)
    assert frames.read_bytes() == before


def test_a_config_named_like_a_baseline_keeps_its_own_row(tmp_path, capsys):
    cfg = tmp_path / "zeros.toml"
    shutil.copy(ROOT / "runs" / "handset" / "static_smooth.toml", cfg)
    assert main(["evaluate", "--config", str(cfg), "--regimes", "slow", "--count", "1", "--duration", "2"]) == 0
    out = capsys.readouterr().out
    # the config is labelled by its file, the baseline by its name (issue 26: never the other way round)
    assert "zeros.toml mae" in out and "zeros mae" in out and "zeros' mae" not in out


@pytest.mark.parametrize("args, needle", [
    (["simulate", "--no-quantise", "--idle-noise", "1e308", "-o", "{tmp}/x.csv"], "idle_noise"),
    (["simulate", "--mount-tilt", "1e308", "-o", "{tmp}/x.csv"], "mount_tilt"),
    (["simulate", "--duration", "86400", "--dt", "0.0001", "-o", "{tmp}/x.csv"], "GiB"),
    (["simulate", "--start", "1", "-o", "{tmp}/x.csv"], "--start: not used without --mocap"),
    (["simulate", "--mocap", "cmu_02_09_swordplay", "--duration", "5", "-o", "{tmp}/x.csv"], "--duration: not used"),
    (["simulate", "-o", "{tmp}/dir.csv"], "is a folder"),
    (["simulate", "--duration", "1", "-o", "/proc/evo-nope.csv"], "evo-nope"),
    (["evaluate", "--regimes", "slow,slow"], "names a regime twice"),
])
def test_bad_flags_and_outputs_give_one_line(tmp_path, capsys, args, needle):
    (tmp_path / "dir.csv").mkdir()
    assert main([a.replace("{tmp}", str(tmp_path)) for a in args]) == 2
    assert needle in one_line(capsys)
    assert not (tmp_path / "x.csv").exists()


def test_a_write_past_the_file_size_limit_is_one_line_and_keeps_the_old_file(tmp_path):
    out = tmp_path / "x.csv"
    out.write_text("old\n")

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    proc = subprocess.run([sys.executable, "-m", "evo.cli", "simulate", "--duration", "30", "-o", str(out)],
                          capture_output=True, text=True, preexec_fn=limit)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert out.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["x.csv"]  # no temporary file left


@pytest.mark.parametrize("what", ["config", "space", "settings", "history"])
def test_non_utf8_files_give_one_line(runs, tmp_path, capsys, what):
    bad = b"\xff\xfe\x00 not text \x80\x81"
    if what == "config":
        p = tmp_path / "c.toml"
        p.write_bytes(bad)
        args = ["evaluate", "--config", str(p)]
    elif what == "space":
        p = tmp_path / "s.toml"
        p.write_bytes(bad)
        args = small(tmp_path, "x", "--space", str(p))
    elif what == "settings":
        a = copy_run(runs, "a", tmp_path)
        (a / "settings.toml").write_bytes(bad)
        args = ["evolve", "--resume", str(a), "--quiet"]
    else:
        a = copy_run(runs, "a", tmp_path)
        (a / "history.csv").write_bytes(bad)
        args = ["compare", str(a), "--count", "1", "--duration", "1", "--no-sweep", "-o", str(tmp_path / "cmp")]
    assert main(args) == 2
    line = one_line(capsys)
    assert str(p if what in ("config", "space") else a) in line and ("UTF-8" in line or "utf-8" in line), line


def test_compare_refuses_a_text_value_in_a_history_before_scoring(runs, tmp_path, capsys):
    a = copy_run(runs, "a", tmp_path)
    lines = (a / "history.csv").read_text().splitlines()
    cells = lines[1].split(",")
    cells[3] = "oops"
    lines[1] = ",".join(cells)
    (a / "history.csv").write_text("\n".join(lines) + "\n")
    assert main(["compare", str(a), "--count", "1", "--duration", "1", "--no-sweep", "-o", str(tmp_path / "c")]) == 2
    assert "line 2, column mean: not a finite number" in one_line(capsys)
    assert not (tmp_path / "c").exists()


def test_compare_without_settings_is_refused(runs, tmp_path, capsys):
    a = copy_run(runs, "a", tmp_path)
    (a / "settings.toml").unlink()
    assert main(["compare", str(a), "--count", "1", "--duration", "1", "--no-sweep", "-o", str(tmp_path / "c")]) == 2
    assert "no settings.toml" in one_line(capsys)


def test_a_failed_figure_leaves_the_previous_report_whole(runs, tmp_path, capsys, monkeypatch):
    out = tmp_path / "cmp"
    args = ["compare", str(runs / "a"), "--regimes", "fast", "--count", "1", "--duration", "1", "--no-sweep",
            "--n-jobs", "1", "-o", str(out)]
    assert main(args) == 0
    before = snapshot(out)
    from evo.report import figures

    def broken(*a, **k):
        raise OSError(28, "No space left on device", str(out / "fitness_a.png"))

    monkeypatch.setattr(figures, "plot_history", broken)
    assert main([*args, "--force"]) == 2  # replacing the report, which the failure must leave whole
    assert "No space left" in one_line(capsys)
    assert snapshot(out) == before
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_a_bvh_with_an_absurd_frame_time(tmp_path):
    from evo.mocap.bvh import read_bvh
    from evo.mocap.errors import MocapError

    text = (ROOT / "evo" / "data" / "mocap" / "cmu_02_09_swordplay.bvh").read_text()
    import re

    p = tmp_path / "ft.bvh"
    p.write_text(re.sub(r"Frame Time:\s*\S+", "Frame Time: 1e300", text))
    with pytest.raises(MocapError, match="Frame Time must be between"):
        read_bvh(p)


def test_numba_without_a_writable_cache_falls_back_with_one_warning():
    code = ("import warnings, numba\n"
            "orig = numba.njit\n"
            "def njit(*a, **k):\n"
            "    if k.get('cache'):\n"
            "        raise RuntimeError('cannot cache function: no locator available')\n"
            "    return orig(*a, **k)\n"
            "numba.njit = njit\n"
            "with warnings.catch_warnings(record=True) as w:\n"
            "    warnings.simplefilter('always')\n"
            "    import evo.estimator.climber.kernel, evo.estimator.kalman.filter\n    import evo.jit as k\n"
            "print(k.CACHE, sum('numba cannot write its cache' in str(x.message) for x in w))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "1"]


# --- processes --------------------------------------------------------------------------

def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_do_not_outlive_a_killed_run(tmp_path, sig):
    args = small(tmp_path, "w")
    args[args.index("--n-jobs") + 1] = "2"
    args[args.index("--generations") + 1] = "500"
    args[args.index("--scenario-duration") + 1] = "10"
    proc = subprocess.Popen([sys.executable, "-m", "evo.cli", *args], stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not RunFolder(tmp_path / "w").exists("checkpoint.json") if (tmp_path / "w").exists() else True:
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.2)
    workers = _children(proc.pid)
    assert workers
    os.kill(proc.pid, sig)
    code = proc.wait(timeout=60)
    assert code == (-9 if sig == signal.SIGKILL else 143)
    deadline = time.monotonic() + 15
    while any(Path(f"/proc/{w}").exists() and "zombie" not in Path(f"/proc/{w}/status").read_text().lower()
              for w in workers):
        assert time.monotonic() < deadline, "workers still alive"
        time.sleep(0.2)
    if sig == signal.SIGTERM:
        assert main(["evolve", "--resume", str(tmp_path / "w"), "--generations", "3", "--n-jobs", "1", "--quiet"]) == 0


def test_two_runs_of_the_same_name_at_once(tmp_path, monkeypatch, capsys):
    """The other process makes the folder between our checks and our mkdir: refused, and its
    folder is left alone."""
    import evo.search.run as run_module

    real = run_module.make_strategy

    def racing(settings):
        (tmp_path / "x").mkdir()
        (tmp_path / "x" / "theirs.txt").write_text("the other run\n")
        return real(settings)

    monkeypatch.setattr(run_module, "make_strategy", racing)
    assert main(small(tmp_path, "x")) == 2
    assert "already exists" in one_line(capsys)
    assert (tmp_path / "x" / "theirs.txt").read_text() == "the other run\n"


@pytest.mark.parametrize("suffix, cell", [(".csv", "abc"), (".parquet", [1.0, 2.0])])
def test_frames_with_a_cell_that_is_not_a_number(tmp_path, capsys, suffix, cell):
    import pandas as pd

    src = tmp_path / "ok.csv"
    assert main(["simulate", "--duration", "1", "-o", str(src)]) == 0
    capsys.readouterr()
    df = pd.read_csv(src)
    df["o2y"] = df["o2y"].astype(object)
    df.at[4, "o2y"] = cell
    bad = tmp_path / f"bad{suffix}"
    if suffix == ".csv":
        df.to_csv(bad, index=False)
    else:
        df["o2y"] = [[v] if not isinstance(v, list) else v for v in df["o2y"]]  # a list-typed column
        df.to_parquet(bad, index=False)
    assert main(["estimate", str(bad), "--baseline", "zeros", "-o", str(tmp_path / "e.csv")]) == 2
    line = one_line(capsys)
    assert str(bad) in line and "column o2y" in line and ("row 1," in line or "row 5," in line), line
