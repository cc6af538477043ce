"""Fresh training draws every few generations (issue 28 item 2; evo/search/refresh.py,
evo/fitness/scenarios.py ``redrawn``, evo/search/base.py ``Strategy.refresh``): the draws'
seeds are disjoint from every other set, the hall of fame's scores are means over the draws
each entry saw (checked against a fresh evaluation), the GA's elites are scored again, a run
is the same for n_jobs 1 and 2 and after a SIGKILL and a resume, and bad input is one line."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from evo.cli import main
from evo.errors import EvoError
from evo.fitness.scenario import REGIMES
from evo.fitness.scenarios import REFRESH_SEED, redrawn, scenario_set, shared_seeds
from evo.search.base import HallOfFame
from evo.search.folder import RunFolder
from evo.search.ga import GeneticAlgorithm
from evo.search.genes import Gene, GeneSpace
from evo.search.parallel import Evaluator
from evo.search.refresh import Draws
from evo.search.settings import RunSettings, training_specs

from test_search_fixture import FIXTURES, evolve, killed_then_resumed, without_time

REFRESH = ("--refresh", "2", "--n-jobs", "1")
RUN_FILES = ("evaluations.csv", "hall_of_fame.csv", "best.toml", "rescores.csv")


def test_draws_keep_the_set_and_take_seeds_no_other_set_has():
    for regime in REGIMES:
        for name in ("train", "train-noisy", "train+gyro"):
            base = scenario_set(name, regime, count=6, duration=7.0)
            assert redrawn(base, 0) == base
            drawn = [redrawn(base, d) for d in (1, 2, 3)]
            for d, specs in enumerate(drawn, start=1):
                assert [s.label for s in specs] == [f"{s.label}~{d}" for s in base]
                assert all(s.seed >= REFRESH_SEED for s in specs)
                # the same scenario but for its seed: regime, duration, noise, gyros, arm
                assert [(s.regime, s.duration, s.noise, s.gyro, s.geometry) for s in specs] == \
                       [(s.regime, s.duration, s.noise, s.gyro, s.geometry) for s in base]
                for other in ("train", "train-noisy", "validation", "heldout", "heldout-long", "sweep"):
                    assert not shared_seeds(specs, scenario_set(other, regime, count=100)), (name, other)
                assert not shared_seeds(specs, scenario_set("mocap"))
            seeds = [s.seed for specs in drawn for s in specs]
            assert len(set(seeds)) == len(seeds)
    # every regime and both training sets at once: still no seed twice in a draw
    every = [s for r in REGIMES for n in ("train", "train-noisy") for s in scenario_set(n, r, count=100)]
    for d in (1, 7):
        seeds = [s.seed for s in redrawn(every, d)]
        assert len(set(seeds)) == len(seeds)


def test_a_scenario_that_is_not_of_a_training_set_is_not_redrawn():
    with pytest.raises(EvoError, match="not of a training set"):
        redrawn(scenario_set("heldout", "fast", count=1), 1)
    with pytest.raises(EvoError, match="0 or more"):
        redrawn(scenario_set("train", "fast", count=1), -1)


def test_draws_follow_the_generation_number():
    d = Draws(scenario_set("train", "slow", count=2, duration=3.0), refresh=3)
    assert [d.draw(g) for g in range(7)] == [0, 0, 0, 1, 1, 1, 2]
    assert [g for g in range(10) if d.new_draw(g)] == [3, 6, 9]
    off = Draws(d.base, refresh=0)
    assert {off.draw(g) for g in range(50)} == {0} and not any(off.new_draw(g) for g in range(50))


def test_the_hall_keeps_the_mean_over_the_draws_it_saw():
    hall = HallOfFame(3)
    hall.update([np.array([1.0]), np.array([2.0]), np.array([3.0])], [0.1, 0.2, 0.3], 1)
    hall.rescore([0.5, 0.2, math.nan])           # the best was lucky on its draw; NaN counts as worst
    assert [(e.genome, e.score, e.draws) for e in hall.entries] == [((2.0,), 0.2, 2), ((1.0,), 0.3, 2),
                                                                     ((3.0,), math.inf, 2)]
    hall.rescore([0.5, 0.0, 0.0])
    assert [(e.genome, e.draws) for e in hall.entries] == [((1.0,), 3), ((2.0,), 3), ((3.0,), 3)]
    assert hall.entries[0].score == pytest.approx(0.2) and hall.entries[1].score == pytest.approx(0.3)
    with pytest.raises(ValueError, match="one score per entry"):
        hall.rescore([0.1])
    restored = HallOfFame(3)
    restored.load(hall.state(), hall.draws())
    assert restored.entries == hall.entries


def test_the_gas_elites_and_hall_are_scored_on_the_new_draw():
    space = GeneSpace((Gene("x", "real", 0.0, 1.0), Gene("y", "real", 0.0, 1.0)))
    ga = GeneticAlgorithm(space, seed=3, population=6, elite=2, hall_of_fame=4)
    g = ga.ask()
    ga.tell(g, [float(np.sum(x)) for x in g])
    elites = [tuple(x) for x in ga.pop[:2]]
    hall = [e.genome for e in ga.hall.entries]
    asked: list[list[tuple]] = []

    def score(genomes):
        asked.append([tuple(x) for x in genomes])
        return [10.0 + i for i in range(len(genomes))]
    assert ga.refresh(score) == 6 and ga.reevaluations == 6 and ga.evaluations == 6
    assert asked == [[*hall, *elites]]           # the hall first, then the elites, each once
    assert sorted(ga.pop_scores[:2]) == [14.0, 15.0]
    state = ga.state_dict()
    again = GeneticAlgorithm(space, seed=3, population=6, elite=2, hall_of_fame=4)
    again.load_state_dict(state)
    assert again.state_dict() == state and [e.draws for e in again.hall.entries] == [2] * 4


@pytest.fixture(scope="module")
def refreshed(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("runs")
    assert main(evolve(runs, "ga-fast", *REFRESH)) == 0
    return runs / "ga-fast"


def test_a_refreshed_run_scores_each_generation_on_its_draw_and_the_hall_on_all_it_saw(refreshed):
    rows = list(csv.reader((refreshed / "evaluations.csv").open()))
    fixture = list(csv.reader((FIXTURES / "ga-fast" / "evaluations.csv").open()))
    # generations 1 and 2 are draw 0, the run's own set: the rows of the run without refresh
    gen = rows[0].index("generation")
    assert [r for r in rows if r[gen] in ("1", "2")] == [r for r in fixture if r[gen] in ("1", "2")]
    assert [r for r in rows if r[gen] == "3"] != [r for r in fixture if r[gen] == "3"]
    rf = RunFolder(refreshed)
    settings = rf.settings()
    assert settings.refresh == 2
    state = rf.read_checkpoint()["strategy"]
    draws = Draws(training_specs(settings), settings.refresh)
    hall = state["hall"]
    assert state["reevaluations"] > 0 and len(state["hall_draws"]) == len(hall)
    with Evaluator(draws.specs(0)) as ev:
        for (score, genome, generation, _index, _key), seen in zip(hall, state["hall_draws"]):
            config = settings.space.decode(np.array(genome))
            first = draws.draw(generation - 1)
            assert seen == draws.draw(3) - first + 1            # its own draw and every later one
            each = [ev.evaluate_on([config], draws.specs(d))[0].score for d in range(first, first + seen)]
            assert score == pytest.approx(float(np.mean(each)), rel=1e-12, abs=0)
    scores = [float(r[1]) for r in list(csv.reader((refreshed / "hall_of_fame.csv").open()))[1:]]
    assert scores == [h[0] for h in hall] == sorted(scores)
    # rescores.csv: one row per hall entry at each new draw (generation 3, draw 1 here)
    rescored = list(csv.DictReader((refreshed / "rescores.csv").open()))
    assert {(r["generation"], r["draw"]) for r in rescored} == {("3", "1")} and rescored


def test_export_checks_a_refreshed_hall_against_its_rescores(refreshed, tmp_path, capsys):
    from test_inputs import one_error_line

    assert main(["export", str(refreshed), "-o", str(tmp_path / "a.toml")]) == 0
    for edit, message in [
        (lambda f: f.write_text(f.read_text().replace(f.read_text().splitlines()[1].rsplit(",", 1)[1], "0.001", 1)),
         "is not an evaluation of"),
        (lambda f: f.unlink(), "rescores.csv: missing"),
        (lambda f: f.write_text("generation,draw\n"), "rescores.csv: line 1: not the columns"),
        (lambda f: f.write_text(f.read_text() + "3,1,x,1,0.5\n"), "rescores.csv: line"),
    ]:
        folder = tmp_path / "r"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(refreshed, folder)
        edit(folder / "rescores.csv")
        assert main(["export", str(folder), "-o", str(tmp_path / "b.toml")]) == 2
        line = one_error_line(capsys, "export")
        assert message in line, line
        assert not (tmp_path / "b.toml").exists()


def test_two_workers_write_the_same_refreshed_run(refreshed, tmp_path):
    assert main(evolve(tmp_path, "ga-fast", "--refresh", "2", "--n-jobs", "2")) == 0
    for f in RUN_FILES:
        assert (tmp_path / "ga-fast" / f).read_bytes() == (refreshed / f).read_bytes(), f
    assert without_time(tmp_path / "ga-fast" / "history.csv") == without_time(refreshed / "history.csv")


@pytest.mark.parametrize("point", ["after-checkpoint:2", "after-hall:3"])
def test_sigkill_at_a_new_draw_then_resume_writes_the_same_run(refreshed, tmp_path, point):
    killed_then_resumed(tmp_path, "ga-fast", point, *REFRESH)
    for f in RUN_FILES:
        assert (tmp_path / "ga-fast" / f).read_bytes() == (refreshed / f).read_bytes(), f
    assert without_time(tmp_path / "ga-fast" / "history.csv") == without_time(refreshed / "history.csv")


def test_a_checkpoint_with_bad_draw_counts_is_refused(refreshed, tmp_path, capsys):
    from test_inputs import assert_resigned_resume_refused

    for edit, message in [(lambda p: p["strategy"]["hall_draws"].pop(), "one count per hall entry"),
                          (lambda p: p["strategy"]["hall_draws"].__setitem__(0, 0), "hall_draws[0] must be"),
                          (lambda p: p["strategy"].update(reevaluations=-1), "reevaluations must be")]:
        folder = tmp_path / "r"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(refreshed, folder)
        assert_resigned_resume_refused(folder, edit, message, capsys, generations=6)


@pytest.mark.parametrize("kwargs, message", [
    ({"scenario_set": "mocap", "refresh": 3}, "the 'mocap' set is fixed"),
    ({"scenario_set": "sweep", "refresh": 1}, "the 'sweep' set is fixed"),
    ({"refresh": -1}, "refresh must be an integer in"),
    ({"refresh": 2.5}, "refresh must be an integer"),
])
def test_refresh_on_a_fixed_set_or_out_of_range_is_one_line(kwargs, message):
    with pytest.raises(EvoError, match=message) as exc:
        RunSettings(name="r", **kwargs)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("run", ["all", "fast"])
def test_a_run_without_refresh_keeps_its_digest(run):
    # committed runs were written before refresh existed: their checkpoints' digests still match
    rf = RunFolder(Path(__file__).parents[1] / "runs" / run)
    settings = rf.settings()
    assert settings.refresh == 0
    assert settings.digest() == rf.read_checkpoint()["settings_digest"]
    assert RunSettings(**{**settings.__dict__, "refresh": 2}).digest() != settings.digest()
