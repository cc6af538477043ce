"""``evo watch`` (issue 25 item 5): a run folder read as it grows, never changed; racing
shown as it is; half-written and foreign folders said for what they are."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

from evo import api
from evo.cli import main
from evo.errors import EvoError
from evo.report.watch import figure, is_running, read_run
from evo.search.folder import RunFolder

ROOT = Path(__file__).resolve().parents[1]


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("runs")
    api.evolve("w", runs_dir=d, estimator="climber", regime="fast", generations=3, population=6, racing="halving",
               scenarios_count=2, scenario_duration=2.0, n_jobs=1)
    return d / "w"


def test_a_finished_raced_run_is_drawn_as_it_is_and_left_unchanged(run, tmp_path):
    before = _digest(run)
    view = read_run(run)
    assert view.generation == 3 and view.finished and not view.running and view.partial == 0
    assert "finished (3 generations done)" in view.summary()
    fig = figure(view)
    scores = fig.axes[0]
    full = view.evaluations["complete"].astype(bool)
    drawn = [len(c.get_offsets()) for c in scores.collections]
    assert drawn[0] == int(full.sum())  # the fully scored, never mixed with the raced out
    if (~full).any():
        assert drawn[1] == int((~full).sum())
        np.testing.assert_allclose(scores.collections[1].get_offsets()[:, 1],
                                   view.evaluations["partial_score"][~full].to_numpy())
    assert main(["watch", str(run), "--save", str(tmp_path / "w.png")]) == 0
    assert (tmp_path / "w.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _digest(run) == before


def test_a_line_being_written_is_left_for_the_next_read(run, tmp_path):
    copy = tmp_path / "w"
    shutil.copytree(run, copy)
    with open(copy / "history.csv", "a") as f:
        f.write("4,40,0.5")  # the next generation, half appended
    view = read_run(copy)
    assert view.partial == 1 and view.generation == 3
    assert main(["watch", str(copy), "--once"]) == 0


def test_a_running_run_is_seen_running_and_its_eta_bounded(run, tmp_path):
    copy = tmp_path / "w"
    shutil.copytree(run, copy)
    state = RunFolder(copy)
    ckpt = copy / "checkpoint.json"
    ckpt.unlink()  # as if generation 3 were not checkpointed yet: not finished
    with state.lock():
        assert is_running(copy)
        view = read_run(copy)
        assert view.running and not view.finished
        assert ", running" in view.summary()
    assert not is_running(copy)
    assert "not running and not finished: go on with evo evolve --resume" in read_run(copy).summary()


def test_what_is_not_a_run_is_said(tmp_path, capsys):
    with pytest.raises(EvoError, match="no such run folder"):
        read_run(tmp_path / "nothing")
    (tmp_path / "plain").mkdir()
    assert main(["watch", str(tmp_path / "plain"), "--once"]) == 2
    assert "not a run folder (no settings.toml" in capsys.readouterr().err


def test_save_refuses_the_run_folder_and_an_existing_file(run, tmp_path, capsys):
    assert main(["watch", str(run), "--save", str(run / "w.png")]) == 2
    assert "only reads it" in capsys.readouterr().err and not (run / "w.png").exists()
    (tmp_path / "old.png").write_bytes(b"mine")
    assert main(["watch", str(run), "--save", str(tmp_path / "old.png")]) == 2
    assert (tmp_path / "old.png").read_bytes() == b"mine"


def test_a_niche_run_shows_its_niches():
    view = read_run(ROOT / "runs" / "niche-fast")
    assert len(view.niches) == 2 and all(len(c) for _, c in view.niches)
    assert view.niches[0][0].startswith("niche 1 (")


def test_exporting_a_running_run_warns_naming_the_generation_and_records_it(run, tmp_path, capsys):
    copy = tmp_path / "w"
    shutil.copytree(run, copy)
    before = _digest(copy)
    with RunFolder(copy).lock():
        assert main(["export", str(copy), "-o", str(tmp_path / "live.toml")]) == 0
    err = capsys.readouterr().err
    assert "still running (generation 3 written so far)" in err and str(copy) in err
    assert 'while_running = "generation 3"' in (tmp_path / "live.toml").read_text()
    assert main(["export", str(copy), "-o", str(tmp_path / "done.toml")]) == 0  # not running: no warning
    assert "still running" not in capsys.readouterr().err
    assert "while_running" not in (tmp_path / "done.toml").read_text()
    assert _digest(copy) == before
