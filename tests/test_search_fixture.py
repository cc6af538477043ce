"""Results do not change: small ``evo evolve`` runs write the same bytes as the evo before the
search-layer rewrite (commit 2ec218d), whose files are committed in tests/fixtures/runs/, for
n_jobs 1 and 2, a real dask LocalCluster, and after a SIGKILL at every write point and a
resume; a format-1 run folder converts and continues exactly (evo/search/, evo/cli/evolve.py,
evo/search/convert.py)."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from evo.cli import main
from evo.search.faults import POINTS

FIXTURES = Path(__file__).parent / "fixtures" / "runs"
SPACE = FIXTURES / "space.toml"
#: The commands that wrote the fixtures (with 2ec218d's evo, which had no racing: ``--racing off``).
COMMANDS = {
    "ga-fast": ["--regime", "fast", "--strategy", "ga", "--generations", "4", "--population", "8", "--seed", "5",
                "--scenarios-count", "1", "--scenario-duration", "5", "--racing", "off"],
    "random-all": ["--regime", "all", "--strategy", "random", "--generations", "2", "--population", "6",
                   "--seed", "3", "--scenarios-count", "1", "--scenario-duration", "3", "--aggregate", "worst",
                   "--no-handset-seeds", "--racing", "off"],
}
SAME = ("evaluations.csv", "hall_of_fame.csv", "best.toml")


def evolve(runs: Path, name: str, *extra: str, generations: str | None = None) -> list[str]:
    args = list(COMMANDS[name])
    if generations:
        args[args.index("--generations") + 1] = generations
    return ["evolve", "--name", name, *args, "--space", str(SPACE), "--runs-dir", str(runs), "--quiet", *extra]


def killed_at(argv: list[str], point: str) -> None:
    """``evo *argv`` in its own process, SIGKILLed at ``point`` (``after-hall:2``, ...) by the
    fault hook (evo/search/faults.py); it must have died there."""
    import os

    proc = subprocess.run([sys.executable, "-m", "evo.cli", *argv], env={**os.environ, "EVO_KILL_AT": point},
                          capture_output=True)
    assert proc.returncode == -9, proc.stderr.decode()


def killed_then_resumed(runs: Path, name: str, point: str, *extra: str, quiet: bool = True
                        ) -> subprocess.CompletedProcess:
    """``evo evolve`` of the fixture run ``name`` (with ``extra``) SIGKILLed at ``point``
    (:func:`killed_at`), then ``evolve --resume`` of its folder, which must succeed; the
    resume's completed process."""
    killed_at(evolve(runs, name, *extra), point)
    res = subprocess.run([sys.executable, "-m", "evo.cli", "evolve", "--resume", str(runs / name),
                          *(["--quiet"] if quiet else [])], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return res


def without_time(path: Path) -> list[list[str]]:
    rows = list(csv.reader(path.open()))
    i = rows[0].index("elapsed_s")
    return [r[:i] + r[i + 1:] for r in rows]


def assert_matches_fixture(folder: Path, name: str) -> None:
    for f in SAME:
        assert (folder / f).read_bytes() == (FIXTURES / name / f).read_bytes(), f
    assert without_time(folder / "history.csv") == without_time(FIXTURES / name / "history.csv")


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_one_worker_writes_the_fixture_bytes(tmp_path, name):
    assert main(evolve(tmp_path, name, "--n-jobs", "1")) == 0
    assert_matches_fixture(tmp_path / name, name)


def test_two_loky_workers_write_the_fixture_bytes(tmp_path):
    assert main(evolve(tmp_path, "ga-fast", "--n-jobs", "2")) == 0
    assert_matches_fixture(tmp_path / "ga-fast", "ga-fast")


def test_a_dask_local_cluster_writes_the_fixture_bytes(tmp_path):
    pytest.importorskip("distributed")
    assert main(evolve(tmp_path, "random-all", "--n-jobs", "2", "--backend", "dask")) == 0
    assert_matches_fixture(tmp_path / "random-all", "random-all")


@pytest.mark.parametrize("point", POINTS)
def test_sigkill_at_each_write_point_then_resume_writes_the_fixture_bytes(tmp_path, point):
    killed_then_resumed(tmp_path, "ga-fast", f"{point}:2", "--n-jobs", "1")
    assert_matches_fixture(tmp_path / "ga-fast", "ga-fast")


def test_a_format_1_folder_converts_and_continues_exactly(tmp_path, capsys):
    old = tmp_path / "old"
    shutil.copytree(FIXTURES / "v1-ga-fast", old)
    before = {p.name: p.read_bytes() for p in old.iterdir()}
    # resume and export refuse it with the way out; conversion needs --trust
    assert main(["evolve", "--resume", str(old), "--quiet"]) == 2
    assert "convert-run" in capsys.readouterr().err
    assert main(["convert-run", str(old)]) == 2
    assert "--trust" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in old.iterdir()} == before
    assert main(["convert-run", str(old), "--trust"]) == 0
    assert not (old / "checkpoint.pkl").exists() and (old / "checkpoint.json").exists()
    # continued to 6 generations, it is the run started with 6
    assert main(["evolve", "--resume", str(old), "--generations", "6", "--quiet"]) == 0
    assert main(evolve(tmp_path / "new", "ga-fast", "--n-jobs", "1", generations="6")) == 0
    for f in ("evaluations.csv", "hall_of_fame.csv"):
        assert (old / f).read_bytes() == (tmp_path / "new" / "ga-fast" / f).read_bytes(), f
    assert without_time(old / "history.csv") == without_time(tmp_path / "new" / "ga-fast" / "history.csv")
