"""Parallel and distributed evaluation give the same bits as one process: one seed, the
same hall of fame and history for n_jobs=1, loky with 2 workers and a real dask
LocalCluster of 2 worker processes (evo/search/parallel.py)."""

from __future__ import annotations

import pytest

from evo.errors import ConfigError
from evo.fitness.fitness import score
from evo.fitness.scenarios import scenario_set
from evo.search.ga import GeneticAlgorithm
from evo.search.parallel import Evaluator, cached_scenarios
from evo.search.loop import search_in_memory
from evo.estimator.climber.space import ClimberSpace

#: A tiny fitness: 2 scenarios of 5 s, a climber with 5 halvings.
SPACE = ClimberSpace(halvings=5)
SPECS = scenario_set("train", "fast", count=2, duration=5.0)


def run_once(n_jobs: int, backend: str):
    ga = GeneticAlgorithm(SPACE.genes, population=8, seed=11, seeds=SPACE.seeds()[:3], key=SPACE.key)
    with Evaluator(SPECS, n_jobs=n_jobs, backend=backend) as ev:
        history = search_in_memory(ga, ev, generations=3, decode=SPACE.decode)
    hall = [(e.score, e.genome, e.generation, e.index) for e in ga.hall.entries]
    return history, hall


@pytest.fixture(scope="module")
def reference():
    return run_once(1, "loky")


def test_in_process_matches_the_pure_score(reference):
    history, hall = reference
    best_config = SPACE.decode(hall[0][1])
    direct = score(best_config, [s.simulate() for s in SPECS]).score
    assert direct == hall[0][0]
    assert len(history) == 3 and history[-1][1] == 8 + 6 + 6


def test_loky_two_workers_is_bit_identical(reference):
    assert run_once(2, "loky") == reference


def test_dask_local_cluster_is_bit_identical(reference):
    pytest.importorskip("distributed")
    assert run_once(2, "dask") == reference


def test_results_come_back_in_submission_order():
    configs = [SPACE.decode(g) for g in SPACE.seeds()]
    with Evaluator(SPECS, n_jobs=2, backend="loky") as ev:
        par = [r.score for r in ev.evaluate(configs)]
    with Evaluator(SPECS) as ev:
        seq = [r.score for r in ev.evaluate(configs)]
    assert par == seq and len(set(seq)) > 1


def test_workers_cache_scenarios_by_spec():
    a = cached_scenarios(SPECS)
    b = cached_scenarios(SPECS)
    assert all(x is y for x, y in zip(a, b))


def test_bad_evaluator_settings():
    with pytest.raises(ConfigError, match="backend"):
        Evaluator(SPECS, backend="mpi")
    with pytest.raises(ConfigError, match="n_jobs"):
        Evaluator(SPECS, n_jobs=0)
    with pytest.raises(ConfigError, match="scheduler"):
        Evaluator(SPECS, backend="loky", scheduler="tcp://x:1")
