"""Shared tests every search strategy must pass (the ask/tell contract, determinism for a
seed, state_dict round trip mid-run), the GA's own guarantees, the operators, and a
recorded-results test that catches any drift of the random stream (evo/search/)."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest

from evo.errors import ConfigError
from evo.estimator.climber.handset import HANDSET
from evo.search.base import Strategy
from evo.search.ga import GeneticAlgorithm
from evo.search.operators.crossover import mixed_crossover, sbx
from evo.search.operators.mutation import mixed_mutation, polynomial, resample_choice
from evo.search.operators.selection import tournament
from evo.search.operators.termination import MaxGenerations, Stagnation, TerminationState, TimeBudget, any_of
from evo.search.random_search import RandomSearch
from evo.search.registry import STRATEGIES
from evo.estimator.climber.space import DEFAULT_SPACE as DEFAULT_CODEC, ClimberSpace

CODEC = ClimberSpace(halvings=(4, 16))
SPACE = CODEC.genes
DEFAULT_SPACE = DEFAULT_CODEC.genes
TARGET = np.random.default_rng(123).random(SPACE.dim)
#: Small parameters per registered strategy for the shared tests (defaults otherwise).
SMALL = {"ga": {"population": 10, "elite": 2}, "random": {"population": 7}, "cma": {"population": 8}}


def objective(genome: np.ndarray) -> float:
    """A cheap, deterministic stand-in for the fitness: distance to a point in unit space."""
    return float(np.sum((SPACE.to_unit(genome) - TARGET) ** 2))


def _factory(cls):
    return lambda seed: cls(SPACE, seed=seed, key=CODEC.key, **SMALL.get(cls.name, {}))


#: Every registered strategy passes the shared tests below, and the GA once more with seeds.
FACTORIES = {name: _factory(cls) for name, cls in STRATEGIES.items()}
FACTORIES["ga-seeded"] = lambda seed: GeneticAlgorithm(SPACE, population=10, seed=seed, key=CODEC.key,
                                                       seeds=[CODEC.encode(c) for c, _ in HANDSET.values()])


def drive(s: Strategy, generations: int) -> list[tuple[float, ...]]:
    out = []
    for _ in range(generations):
        g = s.ask()
        s.tell(g, [objective(x) for x in g])
        out.append(tuple(x for genome in g for x in genome))
    return out


@pytest.fixture(params=sorted(FACTORIES))
def factory(request):
    return FACTORIES[request.param]


def test_ask_returns_valid_genomes(factory):
    s = factory(0)
    genomes = s.ask(5)
    assert len(genomes) == 5
    for g in genomes:
        SPACE.check_genome(g)  # raises if outside the space


def test_ask_tell_contract(factory):
    s = factory(0)
    with pytest.raises(RuntimeError, match="without ask"):
        s.tell([], [])
    g = s.ask()
    with pytest.raises(RuntimeError, match="twice"):
        s.ask()
    with pytest.raises(ValueError, match="one score per genome"):
        s.tell(g, [1.0])
    with pytest.raises(ValueError, match="exactly the genomes"):
        s.tell(g[::-1], [1.0] * len(g))
    s.tell(g, [objective(x) for x in g])
    assert s.generation == 1 and s.evaluations == len(g)
    assert s.best.score == min(objective(x) for x in g)


def test_nan_scores_count_as_worst(factory):
    s = factory(0)
    g = s.ask()
    scores = [math.nan] + [objective(x) for x in g[1:]]
    s.tell(g, scores)
    assert math.isfinite(s.best.score)
    assert all(math.isfinite(e.score) or e.score == math.inf for e in s.hall.entries)


def test_same_seed_same_bits(factory):
    assert drive(factory(7), 4) == drive(factory(7), 4)
    assert drive(factory(7), 2) != drive(factory(8), 2)


def test_state_dict_round_trip_mid_run_continues_identically(factory):
    a = factory(3)
    drive(a, 3)
    state = json.loads(json.dumps(a.state_dict()))   # plain data, as a checkpoint stores it
    b = factory(3)
    b.load_state_dict(state)
    assert drive(a, 3) == drive(b, 3)
    assert [e.score for e in a.hall.entries] == [e.score for e in b.hall.entries]


def test_state_dict_with_a_pending_ask(factory):
    a = factory(5)
    drive(a, 1)
    pending = a.ask()
    b = factory(5)
    b.load_state_dict(json.loads(json.dumps(a.state_dict())))
    b.tell(pending, [objective(x) for x in pending])     # b accepts a's pending genomes
    a.tell(pending, [objective(x) for x in pending])
    assert drive(a, 2) == drive(b, 2)


def test_state_dict_refuses_other_parameters(factory):
    a = factory(1)
    drive(a, 1)
    with pytest.raises(ConfigError):
        factory(2).load_state_dict(a.state_dict())


def test_hall_of_fame_is_best_distinct_sorted(factory):
    s = factory(0)
    seen = {}
    for _ in range(5):
        g = s.ask()
        sc = [objective(x) for x in g]
        s.tell(g, sc)
        for x, v in zip(g, sc):
            seen.setdefault(CODEC.key(x), v)
    hall = s.hall.entries
    assert len({e.key for e in hall}) == len(hall) == min(10, len(seen))
    assert [e.score for e in hall] == sorted(e.score for e in hall)
    assert [e.score for e in hall] == sorted(seen.values())[:len(hall)]


# --- the GA ----------------------------------------------------------------------------

def test_ga_first_generation_holds_the_seeds_unchanged():
    seeds = [DEFAULT_CODEC.encode(c) for c, _ in HANDSET.values()]
    ga = GeneticAlgorithm(DEFAULT_SPACE, population=12, seeds=seeds, key=DEFAULT_CODEC.key)
    first = ga.ask()
    for s, g in zip(seeds, first):
        assert np.array_equal(s, g)
    assert {DEFAULT_CODEC.decode(g) for g in first[:len(seeds)]} == {c for c, _ in HANDSET.values()}


def test_ga_elitism_never_loses_the_best_and_improves():
    ga = GeneticAlgorithm(SPACE, population=16, seed=0, elite=2)
    bests = []
    for _ in range(15):
        g = ga.ask()
        ga.tell(g, [objective(x) for x in g])
        bests.append(ga.pop_scores[0])
    assert all(b2 <= b1 for b1, b2 in zip(bests, bests[1:]))
    assert bests[-1] < 0.75 * bests[0]
    # elites are not re-evaluated: later generations ask population - elite genomes
    assert len(ga.ask()) == 14


def test_ga_beats_random_search_on_a_smooth_objective():
    ga, rs = GeneticAlgorithm(SPACE, population=20, seed=1), RandomSearch(SPACE, population=20, seed=1)
    drive(ga, 20)
    while rs.evaluations < ga.evaluations:
        drive(rs, 1)
    assert ga.best.score < rs.best.score


def test_strategy_parameters_come_from_one_declaration():
    for name, cls in STRATEGIES.items():
        s = cls(SPACE, seed=0, **SMALL.get(name, {}))
        declared = {p.name for p in cls.parameters}
        assert declared <= set(s.params()) and cls.summary
        with pytest.raises(ConfigError, match=f"{name}: unknown parameter 'nope'"):
            cls(SPACE, nope=1)
    ga = GeneticAlgorithm(SPACE, population=10)
    assert ga.params()["mutation_prob"] == max(1 / SPACE.dim, 0.05) == ga.params()["choice_prob"]


def test_ga_parameters_are_validated():
    with pytest.raises(ConfigError, match="population"):
        GeneticAlgorithm(SPACE, population=1)
    with pytest.raises(ConfigError, match="crossover_prob"):
        GeneticAlgorithm(SPACE, crossover_prob=1.5)
    with pytest.raises(ConfigError, match="elite"):
        GeneticAlgorithm(SPACE, population=4, elite=4)


def test_recorded_results_do_not_drift():
    """The exact genomes of a seeded GA run, recorded once: any change to the operators, the
    order of random draws or the space's encoding shows up here. Update deliberately."""
    ga = GeneticAlgorithm(SPACE, population=8, seed=2024, key=CODEC.key)
    asked = drive(ga, 6)
    digest = hashlib.sha256(np.array(asked[-1]).tobytes()).hexdigest()[:16]
    assert (round(ga.best.score, 12), digest) == RECORDED


#: Recorded on 2026-12-12 with numpy 2.4 (PCG64); the bit stream of PCG64 is stable across numpy versions.
#: Recorded again on 2026-12-22 once the operators' powers came from the C library on every
#: machine (evo/search/portable.py): the first digest, 96495eff71bd9b9b, was of an AVX-512
#: machine's numpy `power`, which no other machine reproduced.
RECORDED = (5.226357921423, "4f2afd919dbedb59")


# --- operators -------------------------------------------------------------------------

def test_tournament_prefers_better_and_breaks_ties_by_index():
    rng = np.random.default_rng(0)
    scores = np.array([5.0, 1.0, 3.0, 1.0])
    winners = tournament(scores, 2000, 4, rng)
    counts = np.bincount(winners, minlength=4)
    assert counts[1] > counts[3] > 0 and counts[1] > counts[2] > counts[0]
    assert np.all(tournament(scores, 50, 1000, rng) == 1)


def test_sbx_children_stay_in_bounds_and_between_on_average():
    rng = np.random.default_rng(1)
    a, b = np.full(1000, 0.2), np.full(1000, 0.6)
    c1, c2 = sbx(a, b, eta=15.0, rng=rng, prob_var=1.0)
    assert np.all((c1 >= 0) & (c1 <= 1) & (c2 >= 0) & (c2 <= 1))
    assert abs(np.mean(np.concatenate([c1, c2])) - 0.4) < 0.02
    same = sbx(a, a.copy(), 15.0, rng, 1.0)
    assert np.array_equal(same[0], a)


def test_mutation_probability_zero_changes_nothing_and_one_changes_all():
    rng = np.random.default_rng(2)
    u = rng.random(100)
    assert np.array_equal(polynomial(u, 20.0, 0.0, rng), u)
    assert np.all(polynomial(u, 20.0, 1.0, rng) != u)
    g = np.zeros(100)
    moved = resample_choice(g, np.full(100, 3.0), 1.0, rng)
    assert np.all(moved != 0) and set(moved) <= {1.0, 2.0}


def test_mixed_operators_keep_untouched_genes_exact_and_choices_integral():
    rng = np.random.default_rng(3)
    a = DEFAULT_CODEC.encode(HANDSET["velocity_sq_0p05"][0])
    b = DEFAULT_CODEC.encode(HANDSET["position_sq_0p05"][0])
    for _ in range(50):
        c1, c2 = mixed_crossover(DEFAULT_SPACE, a, b, rng, 0.9, 15.0)
        m = mixed_mutation(DEFAULT_SPACE, c1, rng, 0.05, 0.05, 20.0)
        for g in (c1, c2, m):
            DEFAULT_SPACE.check_genome(g)
        # a gene equal in both parents can only change by mutation
        same = (a == b) & (c1 == m)
        assert np.all(c1[same] == a[same])


def test_termination_criteria():
    assert MaxGenerations(3).done(TerminationState(3, 0.0)) and not MaxGenerations(3).done(TerminationState(2, 0.0))
    assert TimeBudget(10).done(TerminationState(2, 8.0, last_generation_s=3.0))
    assert not TimeBudget(10).done(TerminationState(2, 5.0, last_generation_s=3.0))
    assert Stagnation(3).done(TerminationState(6, 0.0, best=1.0, best_generation=2))
    assert not Stagnation(3).done(TerminationState(5, 0.0, best=1.0, best_generation=2))
    assert "time budget" in any_of(100, 1.0, None).done(TerminationState(1, 2.0))
    assert any_of(None, None, None).done(TerminationState(100, 1e9)) is None


def test_a_long_search_keeps_its_state_bounded():
    """Memory stays flat over a long run: what a strategy carries (and checkpoints) does not
    grow with the number of generations."""
    ga = GeneticAlgorithm(DEFAULT_SPACE, population=16, seed=3, key=DEFAULT_CODEC.key)
    rng = np.random.default_rng(0)
    sizes = {}
    for generation in range(1, 301):
        genomes = ga.ask()
        ga.tell(genomes, [float(rng.random()) for _ in genomes])  # a cheap stand-in objective
        if generation in (20, 300):
            sizes[generation] = len(json.dumps(ga.state_dict()))
    assert sizes[300] <= sizes[20] * 1.05
