"""The validation set that picks what ``evo export`` takes (issue 28 item 2;
evo/search/validation.py, evo/fitness/scenarios.py "validation", evo/cli/export.py): seeds
disjoint from every other set, a run with validation writes its fixture's bytes plus
validation.csv, the same for n_jobs 1 and 2 and after a SIGKILL and a resume, export takes the
entry best on validation, and the bad input of issue 28 is one line."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from evo.cli import main
from evo.fitness.scenario import REGIMES
from evo.fitness.scenarios import scenario_set, shared_seeds
from evo.search.folder import RunFolder
from evo.search.parallel import Evaluator
from evo.search.validation import read_validation, validation_pick, validation_specs

from test_search_fixture import (SPACE as FIXTURE_SPACE, assert_matches_fixture, evolve, killed_at, killed_then_resumed,
                                 without_time)

VALIDATE = ("--validation", "2", "--validation-every", "2")


def test_validation_seeds_are_disjoint_from_every_other_set():
    for regime in REGIMES:
        val = scenario_set("validation", regime, count=200)
        assert all(s.name.startswith(f"validation-{regime}-") for s in val)
        for other in ("train", "train-noisy", "heldout", "sweep", "train-live"):
            assert not shared_seeds(val, scenario_set(other, regime, count=100)), other
        assert not shared_seeds(val, scenario_set("mocap"))
    # across regimes too: a regime-"all" run validates on every regime's own seeds
    seeds = [s.seed for r in REGIMES for s in scenario_set("validation", r, count=200)]
    assert len(set(seeds)) == len(seeds)


def test_shared_seeds_names_both_scenarios():
    a = scenario_set("validation", "fast", count=2)
    b = scenario_set("train", "fast", count=20_002)
    assert shared_seeds(a, b) == [("validation-fast-0", "train-fast-20000"), ("validation-fast-1", "train-fast-20001")]


@pytest.fixture(scope="module")
def validated(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("runs")
    assert main(evolve(runs, "ga-fast", "--n-jobs", "1", *VALIDATE)) == 0
    return runs / "ga-fast"


def test_validation_changes_nothing_of_the_search_and_scores_the_hall(validated):
    assert_matches_fixture(validated, "ga-fast")          # evaluations, hall, best.toml: the bytes without it
    rf = RunFolder(validated)
    settings = rf.settings()
    rows = read_validation(rf, settings.space.genes)
    hall = rf.hall_of_fame(settings.space.genes)
    assert [(r["rank"], r["score"], r["genome"]) for r in rows] == [(h["rank"], h["score"], h["genome"]) for h in hall]
    with Evaluator(validation_specs(settings)) as ev:
        fresh = [r.score for r in ev.evaluate([settings.space.decode(np.array(r["genome"])) for r in rows])]
    assert [r["validation"] for r in rows] == fresh       # each the run's objective on the validation set
    assert [s.label for s in validation_specs(settings)] == ["validation-fast-0", "validation-fast-1"]


def test_two_workers_write_the_same_validation_file(validated, tmp_path):
    assert main(evolve(tmp_path, "ga-fast", "--n-jobs", "2", *VALIDATE)) == 0
    assert (tmp_path / "ga-fast" / "validation.csv").read_bytes() == (validated / "validation.csv").read_bytes()


@pytest.mark.parametrize("point", ["after-hall:2", "after-validation:2", "after-checkpoint:2", "after-validation:4"])
def test_sigkill_then_resume_writes_the_same_validation_file(validated, tmp_path, point):
    killed_then_resumed(tmp_path, "ga-fast", point, "--n-jobs", "1", *VALIDATE)
    folder = tmp_path / "ga-fast"
    assert_matches_fixture(folder, "ga-fast")
    assert (folder / "validation.csv").read_bytes() == (validated / "validation.csv").read_bytes()


def test_export_takes_the_entry_best_on_validation_and_rank_still_works(validated, tmp_path, capsys):
    from evo.estimator.registry import load_config

    rf = RunFolder(validated)
    settings = rf.settings()
    rows = read_validation(rf, settings.space.genes)
    best = validation_pick(rows)
    assert best["validation"] == min(r["validation"] for r in rows)
    assert best["rank"] != 1          # in this run the training best is not the validation best
    assert main(["export", str(validated), "-o", str(tmp_path / "v.toml")]) == 0
    assert "best on validation" in capsys.readouterr().out
    config = load_config(tmp_path / "v.toml")
    prov = dict(config.provenance)
    assert prov["selected_by"] == "validation" and float(prov["validation_score"]) == best["validation"]
    assert prov["rank"] == str(best["rank"]) and float(prov["score"]) == best["score"]
    from dataclasses import replace
    assert replace(config, provenance=()) == replace(settings.space.decode(np.array(best["genome"])), provenance=())
    assert main(["export", str(validated), "-o", str(tmp_path / "r1.toml"), "--rank", "1"]) == 0
    assert "selected_by" not in dict(load_config(tmp_path / "r1.toml").provenance)


def test_export_refuses_an_edited_or_missing_validation_file(validated, tmp_path, capsys):
    import shutil

    run = tmp_path / "ga-fast"
    shutil.copytree(validated, run)
    text = (run / "validation.csv").read_text().splitlines(keepends=True)
    fields = text[1].split(",")
    fields[1] = repr(float(fields[1]) - 0.01)          # a training score that is no evaluation's
    (run / "validation.csv").write_text("".join([text[0], ",".join(fields), *text[2:]]))
    assert main(["export", str(run), "-o", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err
    assert "validation.csv: line 2" in err and "not an evaluation" in err and len(err.strip().splitlines()) == 1
    # a validation score edited (training score, genome intact) disagrees with the checkpoint
    good = text[1].split(",")
    good[2] = repr(float(good[2]) / 2)
    (run / "validation.csv").write_text("".join([text[0], ",".join(good), *text[2:]]))
    assert main(["export", str(run), "-o", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err
    assert "validation.csv: line 2: validation score" in err and "checkpoint recorded" in err
    (run / "validation.csv").unlink()
    assert main(["export", str(run), "-o", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err
    assert "no validation.csv yet" in err and "--rank" in err
    assert not (tmp_path / "x.toml").exists()


@pytest.mark.parametrize("args, message", [
    (["--scenarios-count", "20001", "--validation", "2"],
     "1 validation scenario(s) share their seed with the training set (validation-fast-0 = train-fast-20000)"),
    (["--validation", "60001"], "share their seed with the held-out set (validation-fast-60000 = heldout-fast-nominal-0"),
    (["--generations", "3", "--validation", "1", "--validation-every", "5"],
     "--generations 3 is too small for the validation schedule (--validation-every 5): give at least 5"),
    (["--validation", "-1"], "validation must be an integer in [0, 100000], got -1"),
    (["--validation-every", "3", "--validation", "0"], "--validation-every goes with validation (--validation N"),
])
def test_bad_validation_settings_are_one_line_and_make_no_folder(tmp_path, capsys, args, message):
    cmd = ["evolve", "--name", "x", "--regime", "fast", "--runs-dir", str(tmp_path), "--scenario-duration", "1",
           "--quiet", *args]
    assert main(cmd) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("evo evolve: error:") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_validation_cannot_change_on_resume(validated, capsys):
    assert main(["evolve", "--resume", str(validated), "--validation", "3"]) == 2
    assert "--validation cannot change on --resume" in capsys.readouterr().err


def test_a_gyro_run_validates_on_the_training_distribution_with_gyros():
    from evo.fitness.scenarios import TRAIN_GYRO
    from evo.search.settings import RunSettings

    specs = validation_specs(RunSettings(name="g", scenario_set="train+gyro", validation=1))
    assert [s.label for s in specs] == [f"validation-{r}-0+gyro" for r in ("fast", "medium", "slow")]
    assert all(s.gyro == TRAIN_GYRO for s in specs)
    assert validation_specs(RunSettings(name="off", validation=0)) == []
    # a run made before validation existed (or with it off) keeps its digest
    assert RunSettings(name="d", validation=0).digest() == RunSettings(name="d", validation=0,
                                                                       validation_every=5).digest()


@pytest.mark.parametrize("kwargs, expected", [
    ({}, 3),                                                   # the default: on (docs/search.md "Validation")
    ({"scenario_set": "train-noisy+gyro"}, 3),
    ({"generations": 4}, 0),                                   # shorter than its schedule: off, not refused
    ({"generations": 4, "validation_every": 2}, 3),
    ({"scenario_set": "mocap"}, 0),                            # a fixed set: off
    ({"scenario_set": "sweep"}, 0),
    ({"validation": 0}, 0),
    ({"validation": 5}, 5),
])
def test_validation_is_on_by_default_where_it_fits(kwargs, expected):
    from evo.search.settings import RunSettings

    s = RunSettings(name="v", **kwargs)
    assert s.validation == expected
    # settings.toml records the resolved value: a resume reads back the same settings
    back = RunSettings.from_dict(s.to_dict(), "settings.toml")
    assert back.validation == expected and back.digest() == s.digest()


def test_the_api_exports_the_validation_pick_too(validated, tmp_path):
    from evo.api import _result

    result = _result(validated, 4, "generations")
    prov = dict(result.export(tmp_path / "a.toml").provenance)
    rf = RunFolder(validated)
    assert prov["selected_by"] == "validation"
    assert prov["rank"] == str(validation_pick(read_validation(rf, rf.settings().space.genes))["rank"])
    assert dict(result.export(tmp_path / "b.toml", rank=1).provenance)["rank"] == "1"


# --- stopping on validation (--validation-patience) ----------------------------------------

PATIENT = ("--validation", "2", "--validation-every", "1", "--generations", "12")


def _checkpoint(folder: Path) -> dict:
    return RunFolder(folder).read_checkpoint()


@pytest.fixture(scope="module")
def patient(tmp_path_factory) -> tuple[Path, Path]:
    """The same 12-generation run without patience and with patience 2."""
    runs = tmp_path_factory.mktemp("patience")
    full, stopped = runs / "full", runs / "stopped"
    full.mkdir(), stopped.mkdir()
    assert main(evolve(full, "ga-fast", "--n-jobs", "1", *PATIENT)) == 0
    assert main(evolve(stopped, "ga-fast", "--n-jobs", "1", *PATIENT, "--validation-patience", "2")) == 0
    return full / "ga-fast", stopped / "ga-fast"


def test_patience_stops_the_run_where_the_pick_stopped_improving_and_changes_nothing_before(patient):
    full, stopped = patient
    gens = len((stopped / "history.csv").read_text().splitlines()) - 1
    assert 2 <= gens < 12                                   # it stopped early, at a validation point
    state = _checkpoint(stopped)
    reason = state["loop"]["finished"]
    assert reason.startswith("validation: no better validation score") and "in 2 validation points" in reason
    val = state["callbacks"]["validation"]
    assert val["stale"] == 2 and val["best"] <= min(v for _, v in val["scores"])
    # Patience only cuts the run: every evaluation and history row is the full run's.
    for name in ("evaluations.csv", "history.csv"):
        a = without_time(stopped / name) if name == "history.csv" else list(csv.reader((stopped / name).open()))
        b = without_time(full / name) if name == "history.csv" else list(csv.reader((full / name).open()))
        assert a == b[: len(a)], name


@pytest.mark.parametrize("point", ["after-validation", "after-checkpoint"])
def test_a_run_killed_at_its_validation_stop_resumes_to_the_same_stop(patient, tmp_path, point):
    _, stopped = patient
    gens = len((stopped / "history.csv").read_text().splitlines()) - 1
    res = killed_then_resumed(tmp_path, "ga-fast", f"{point}:{gens}", "--n-jobs", "1", *PATIENT,
                              "--validation-patience", "2", quiet=False)
    folder = tmp_path / "ga-fast"
    assert "validation: no better validation score" in res.stdout
    for name in ("evaluations.csv", "hall_of_fame.csv", "best.toml", "validation.csv"):
        assert (folder / name).read_bytes() == (stopped / name).read_bytes(), name
    assert without_time(folder / "history.csv") == without_time(stopped / "history.csv")


def test_a_resume_with_more_patience_goes_on_and_patience_needs_validation(patient, tmp_path, capsys):
    import shutil

    full, stopped = patient
    run = tmp_path / "ga-fast"
    shutil.copytree(stopped, run)
    before = len((run / "history.csv").read_text().splitlines())
    assert main(["evolve", "--resume", str(run), "--quiet", "--validation-patience", "0"]) == 0
    assert without_time(run / "history.csv") == without_time(full / "history.csv")   # on to generation 12
    assert len((run / "history.csv").read_text().splitlines()) > before
    assert (run / "evaluations.csv").read_bytes() == (full / "evaluations.csv").read_bytes()
    cmd = ["evolve", "--name", "x", "--regime", "fast", "--runs-dir", str(tmp_path), "--scenario-duration", "1",
           "--quiet", "--validation-patience", "2", "--validation", "0"]
    assert main(cmd) == 2
    err = capsys.readouterr().err
    assert "--validation-patience goes with --validation N" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("edit, message", [
    (lambda v: v.update(stale=-1), "callbacks.validation.stale must be an integer in [0, inf], got -1"),
    (lambda v: v.update(stale=1.5), "callbacks.validation.stale must be an integer"),
    (lambda v: v.update(best="0.1"), "callbacks.validation.best must be a number, got '0.1'"),
    (lambda v: v.update(best=True), "callbacks.validation.best must be a number, got True"),
])
def test_a_resigned_validation_state_is_checked(patient, tmp_path, capsys, edit, message):
    import shutil

    _, stopped = patient
    run = tmp_path / "ga-fast"
    shutil.copytree(stopped, run)
    rf = RunFolder(run)
    payload = rf.read_checkpoint()
    edit(payload["callbacks"]["validation"])
    rf.write_checkpoint(payload)                     # signed again, as a user with sha256sum could
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert main(["evolve", "--resume", str(run), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and str(run / "checkpoint.json") in err and len(err.strip().splitlines()) == 1, err
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before


def test_an_old_checkpoint_without_the_patience_state_resumes(validated, tmp_path):
    """A validation run checkpointed before patience existed (no best, no stale) resumes as before."""
    import shutil

    run = tmp_path / "ga-fast"
    shutil.copytree(validated, run)
    rf = RunFolder(run)
    payload = rf.read_checkpoint()
    for k in ("best", "stale"):
        payload["callbacks"]["validation"].pop(k)
    rf.write_checkpoint(payload)
    assert main(["evolve", "--resume", str(run), "--quiet"]) == 0   # finished: nothing more to do
    assert (run / "validation.csv").read_bytes() == (validated / "validation.csv").read_bytes()


def test_the_default_validation_run_resumed_with_fewer_generations_stops_and_validates(tmp_path):
    """A run made with the default validation (every 5 generations) and resumed with fewer
    generations stops there and validates its hall at that last generation: only a new run is
    refused a schedule it would never reach (--generations is an execution setting)."""
    base = ["--regime", "fast", "--strategy", "ga", "--population", "4", "--scenarios-count", "1",
            "--scenario-duration", "2", "--space", str(FIXTURE_SPACE), "--runs-dir", str(tmp_path), "--quiet",
            "--n-jobs", "1"]
    # killed after generation 2 of 8 (validation on by default: 3 per regime, every 5)
    killed_at(["evolve", "--name", "d", "--generations", "8", *base], "after-checkpoint:2")
    run = tmp_path / "d"
    assert RunFolder(run).settings().validation == 3
    assert main(["evolve", "--resume", str(run), "--generations", "3", "--quiet"]) == 0
    rows = read_validation(RunFolder(run), RunFolder(run).settings().space.genes)
    assert rows and {r["generation"] for r in rows} <= {1, 2, 3}      # the hall at generation 3, validated
