"""The stability term of issue 28 item 2 (``--objective positions_mae+0.5sd``;
evo/fitness/fitness.py ``Objective.spread``): the score is the aggregate plus λ times the
spread of the per-scenario values, an objective without it keeps its bits, racing's exact
bound refuses it, and a search trains on it."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from evo.cli import main
from evo.errors import ConfigError, EvoError
from evo.fitness.fitness import Objective, score
from evo.fitness.scenarios import scenario_set
from evo.search.racing import Racing, race
from evo.search.settings import RunSettings

from test_search_fixture import SPACE


@pytest.fixture(scope="module")
def scenarios():
    return [s.simulate() for s in scenario_set("train", "medium", count=3, duration=3.0)]


def test_the_term_is_lambda_times_the_spread_of_the_scenarios(scenarios):
    plain = score("gravity", scenarios)
    for lam in (0.5, 2.0):
        r = score("gravity", scenarios, Objective.parse(f"positions_mae+{lam:g}sd"))
        values = np.array(list(plain.scenarios.values()))
        assert r.scenarios == plain.scenarios and r.breakdown == plain.breakdown
        assert r.score == pytest.approx(values.mean() + lam * values.std(), rel=1e-12)
        assert r.score > plain.score                     # three scenarios never score alike
    # λ = 0 is the plain objective, bit for bit
    assert score("gravity", scenarios, Objective.parse("positions_mae+0sd")).score == plain.score


@pytest.mark.parametrize("text, name, spread", [("positions_mae", "positions_mae", 0.0),
                                                ("tip_mse+0.25sd", "tip_mse+0.25sd", 0.25),
                                                ("stream_aligned_positions_mae+1sd", "stream_aligned_positions_mae+1sd", 1.0)])
def test_objective_names_round_trip(text, name, spread):
    o = Objective.parse(text)
    assert (o.name, o.spread) == (name, spread) and Objective.parse(o.name) == o


@pytest.mark.parametrize("text, message", [("positions_mae+x", "a stability term is +LAMBDA sd"),
                                           ("positions_mae+0.5", "a stability term is +LAMBDA sd"),
                                           ("positions_mae+-1sd", "spread must be in [0, 100]"),
                                           ("positions_mae+1e9sd", "spread must be in [0, 100]"),
                                           ("positions_mae+nansd", "spread must be a number")])
def test_a_bad_term_is_one_line(text, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("+", r"\+")) as exc:
        Objective.parse(text)
    assert "\n" not in str(exc.value)


def test_racings_exact_bound_refuses_the_term_and_halving_takes_it(scenarios):
    with pytest.raises(EvoError, match="no exact bound"):
        RunSettings(name="r", objective="positions_mae+0.5sd", racing="bound")
    with pytest.raises(ConfigError, match="no exact bound"):
        race(1, ["a"], ["g"], [10], lambda tasks: [], Objective(spread=1.0), "mean", Racing("bound"))
    assert RunSettings(name="r", objective="positions_mae+0.5sd").race.rule == "halving"


def test_a_search_trains_on_the_term(tmp_path):
    args = ["evolve", "--regime", "medium", "--name", "s", "--generations", "2", "--population", "4",
            "--strategy", "ga", "--scenarios-count", "3", "--scenario-duration", "3", "--objective",
            "positions_mae+0.5sd", "--space", str(SPACE), "--runs-dir", str(tmp_path), "--n-jobs", "1", "--quiet"]
    assert main(args) == 0
    from evo.search.folder import RunFolder
    from evo.search.parallel import Evaluator
    from evo.search.settings import training_specs

    rf = RunFolder(tmp_path / "s")
    settings = rf.settings()
    rows = list(csv.DictReader((tmp_path / "s" / "hall_of_fame.csv").open()))
    genome = np.array([float(rows[0][n]) for n in settings.space.genes.names])
    with Evaluator(training_specs(settings), settings.objective) as ev:
        again = ev.evaluate([settings.space.decode(genome)])[0]
    with Evaluator(training_specs(settings)) as ev:
        plain = ev.evaluate([settings.space.decode(genome)])[0]
    assert float(rows[0]["score"]) == again.score > plain.score
