"""The genetic algorithm (thesis: "Finding optimal algorithm settings" — a GA evolves the
weights and exponents; SPEC §1, §6; docs/search.md "The genetic algorithm").

Generational GA with elitism over a :class:`SearchSpace`:

1. The first ``ask`` returns the seeds (e.g. the hand-set configs, encoded) followed by
   genomes drawn uniformly in unit coordinates, ``population`` in all.
2. Each later ``ask`` breeds ``population - elite`` children: parents by ``tournament``
   selection, :func:`mixed_crossover` (SBX / uniform) with probability ``crossover_prob``,
   then :func:`mixed_mutation` (polynomial / resampling).
3. ``tell`` forms the next population: the ``elite`` best of the old population (already
   scored, never re-evaluated) plus the children, sorted best first (stable, so ties keep
   their order and the result is deterministic).

All randomness goes through ``self.rng``; the amount drawn per child is fixed, so the
stream depends only on the seed and the scores told.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from evo.search.base import Strategy, float_in, int_in
from evo.search.operators.crossover import mixed_crossover
from evo.search.operators.mutation import mixed_mutation
from evo.search.operators.selection import tournament
from evo.search.space import SearchSpace


class GeneticAlgorithm(Strategy):
    """A generational GA with elitism and a hall of fame.

    Args:
        space: the search space.
        population: individuals per generation.
        seed: the random generator's seed.
        elite: best individuals carried over unchanged each generation.
        tournament: contestants per tournament.
        crossover_prob: probability that a pair of parents is recombined.
        eta_crossover: SBX distribution index.
        mutation_prob: per-gene probability of polynomial mutation (numeric genes);
            default 1 / (number of genes) rounded up to at least 1/20.
        eta_mutation: polynomial-mutation distribution index.
        choice_prob: per-gene probability that a choice gene is resampled; default = mutation_prob.
        seeds: genomes placed first in the initial population.
        hall_of_fame: distinct best genomes kept.
    """

    name = "ga"
    _parameter_constraints = {
        "population": int_in(2, 100_000),
        "elite": int_in(0, 100_000),
        "tournament": int_in(1, 1000),
        "crossover_prob": float_in(0.0, 1.0),
        "eta_crossover": float_in(0.0, 1000.0),
        "mutation_prob": float_in(0.0, 1.0),
        "eta_mutation": float_in(0.0, 1000.0),
        "choice_prob": float_in(0.0, 1.0),
    }

    def __init__(self, space: SearchSpace, population: int = 24, seed: int = 0, elite: int = 2,
                 tournament: int = 3, crossover_prob: float = 0.9, eta_crossover: float = 15.0,
                 mutation_prob: float | None = None, eta_mutation: float = 20.0,
                 choice_prob: float | None = None, seeds: Sequence[np.ndarray] = (),
                 hall_of_fame: int = 10) -> None:
        super().__init__(space, seed, hall_of_fame)
        if mutation_prob is None:
            mutation_prob = max(1.0 / space.dim, 0.05)
        if choice_prob is None:
            choice_prob = mutation_prob
        self.population = population
        self.elite = elite
        self.tournament_size = tournament
        self.crossover_prob = float(crossover_prob)
        self.eta_crossover = float(eta_crossover)
        self.mutation_prob = float(mutation_prob)
        self.eta_mutation = float(eta_mutation)
        self.choice_prob = float(choice_prob)
        self._validate_params({
            "population": population, "elite": elite, "tournament": tournament,
            "crossover_prob": self.crossover_prob, "eta_crossover": self.eta_crossover,
            "mutation_prob": self.mutation_prob, "eta_mutation": self.eta_mutation,
            "choice_prob": self.choice_prob,
        })
        if elite >= population:
            from evo.errors import ConfigError
            raise ConfigError(f"ga: elite ({elite}) must be smaller than population ({population})")
        self.seeds = np.array([space.check_genome(s) for s in seeds], dtype=float).reshape(-1, space.dim)
        self.pop: np.ndarray | None = None       # (P, dim), sorted best first
        self.pop_scores: np.ndarray | None = None

    def params(self) -> dict[str, Any]:
        return {**super().params(), "population": self.population, "elite": self.elite,
                "tournament": self.tournament_size, "crossover_prob": self.crossover_prob,
                "eta_crossover": self.eta_crossover, "mutation_prob": self.mutation_prob,
                "eta_mutation": self.eta_mutation, "choice_prob": self.choice_prob,
                "seeds": [list(map(float, s)) for s in self.seeds]}

    def _batch_size(self) -> int:
        return self.population if self.pop is None else self.population - self.elite

    def _initial(self, n: int) -> np.ndarray:
        seeds = self.seeds[:n]
        rest = self.space.sample(n - len(seeds), self.rng)
        return np.concatenate([seeds, rest]) if len(seeds) else rest

    def _internal_ask(self, n: int) -> np.ndarray:
        if self.pop is None:
            return self._initial(n)
        children = []
        while len(children) < n:
            a, b = tournament(self.pop_scores, 2, self.tournament_size, self.rng)
            c1, c2 = mixed_crossover(self.space, self.pop[a], self.pop[b], self.rng,
                                     self.crossover_prob, self.eta_crossover)
            for c in (c1, c2):
                children.append(mixed_mutation(self.space, c, self.rng, self.mutation_prob,
                                               self.choice_prob, self.eta_mutation))
        return np.array(children[:n])

    def _internal_tell(self, genomes: np.ndarray, scores: np.ndarray) -> None:
        if self.pop is None:
            pool, pool_scores = genomes, scores
        else:
            k = min(self.elite, len(self.pop))
            pool = np.concatenate([self.pop[:k], genomes])
            pool_scores = np.concatenate([self.pop_scores[:k], scores])
        order = np.argsort(pool_scores, kind="stable")[: self.population]
        self.pop, self.pop_scores = pool[order].copy(), pool_scores[order].copy()

    def _internal_state(self) -> dict[str, Any]:
        return {"pop": None if self.pop is None else self.pop.copy(),
                "pop_scores": None if self.pop_scores is None else self.pop_scores.copy()}

    def _load_internal_state(self, state: dict[str, Any]) -> None:
        self.pop = None if state["pop"] is None else np.array(state["pop"], dtype=float)
        self.pop_scores = None if state["pop_scores"] is None else np.array(state["pop_scores"], dtype=float)
