"""A run folder cannot run code (issue: data-only checkpoints): a planted pickle whose
``__reduce__`` calls ``os.system`` is refused by ``evo evolve --resume``, by ``evo export`` and
``evo compare`` (which never read checkpoints), by ``evo convert-run`` without ``--trust``, and
even with ``--trust`` (the unpickler accepts numpy arrays only); the command never runs and no
file changes. Symbolic links inside a run folder are refused, not followed."""

from __future__ import annotations

import hashlib
import os
import pickle
import shutil
from pathlib import Path

import pytest

from evo.cli import main

FIXTURES = Path(__file__).parent / "fixtures" / "runs"


class Payload:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def plant(folder: Path, marker: Path) -> None:
    body = pickle.dumps({"run_format": 1, "strategy": Payload(marker)})
    (folder / "checkpoint.pkl").write_bytes(b"EVOCKPT1" + len(body).to_bytes(8, "little")
                                            + hashlib.sha256(body).digest() + body)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file() and p.name != ".lock"}


def test_the_payload_would_run_code_if_unpickled(tmp_path):
    marker = tmp_path / "ran"
    pickle.loads(pickle.dumps(Payload(marker)))  # the control: a plain unpickle runs it
    assert marker.exists()


@pytest.mark.parametrize("layout", ["format-1 folder", "format-2 folder with a pickle"])
def test_a_planted_pickle_never_runs(tmp_path, capsys, layout):
    folder, marker = tmp_path / "run", tmp_path / "ran"
    shutil.copytree(FIXTURES / "v1-ga-fast", folder)
    if layout != "format-1 folder":  # today's settings, the JSON checkpoint removed
        assert main(["convert-run", str(folder), "--trust"]) == 0
        (folder / "checkpoint.json").unlink()
    plant(folder, marker)
    before = snapshot(folder)
    for args in (["evolve", "--resume", str(folder), "--quiet"], ["convert-run", str(folder)],
                 ["convert-run", str(folder), "--trust"]):
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "error:" in err, err
        assert not marker.exists(), args
        assert snapshot(folder) == before, args
    if layout == "format-1 folder":  # the refusal names what the pickle asked for
        assert "posix.system" in err or "os.system" in err


def test_symbolic_links_in_a_run_folder_are_refused(tmp_path, capsys):
    folder = tmp_path / "run"
    shutil.copytree(FIXTURES / "v1-ga-fast", folder)
    assert main(["convert-run", str(folder), "--trust"]) == 0
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me\n")
    (folder / "evaluations.csv").rename(tmp_path / "moved.csv")
    (folder / "evaluations.csv").symlink_to(victim)
    assert main(["evolve", "--resume", str(folder), "--generations", "6", "--quiet"]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert victim.read_text() == "keep me\n"
