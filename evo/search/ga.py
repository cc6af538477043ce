"""The genetic algorithm (thesis: "Finding optimal algorithm settings" — a GA evolves the
weights and exponents; SPEC §1, §6; docs/search.md "The genetic algorithm").

Generational GA with elitism over a :class:`~evo.search.genes.GeneSpace`:

1. The first ``ask`` returns the seeds (e.g. the hand-set configs, encoded) followed by
   genomes drawn uniformly in unit coordinates, ``population`` in all.
2. Each later ``ask`` breeds ``population - elite`` children: parents by ``tournament``
   selection, :func:`mixed_crossover` (SBX / uniform) with probability ``crossover_prob``,
   then :func:`mixed_mutation` (polynomial / resampling).
3. ``tell`` forms the next population: the ``elite`` best of the old population (already
   scored, never re-evaluated, except on a new training draw of ``--refresh``) plus the
   children, sorted best first (stable, so ties keep their order and the result is
   deterministic).

All randomness goes through ``self.rng``; the amount drawn per child is fixed, so the
stream depends only on the seed and the scores told.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from evo.errors import ConfigError
from evo.schema import Interval
from evo.search.base import Param, Strategy, as_array, as_list
from evo.search.operators.crossover import mixed_crossover
from evo.search.operators.mutation import mixed_mutation
from evo.search.operators.selection import tournament


class GeneticAlgorithm(Strategy):
    """A generational GA with elitism and a hall of fame (parameters: :attr:`parameters`;
    ``mutation_prob`` defaults to 1 / (number of genes), at least 1/20, and ``choice_prob``
    to ``mutation_prob``)."""

    name = "ga"
    summary = "generational genetic algorithm: tournament selection, SBX/uniform crossover, polynomial mutation, elitism"
    parameters = (
        Param("population", 32, Interval(2, 100_000, integer=True), "individuals per generation"),
        Param("elite", 2, Interval(0, 100_000, integer=True), "best individuals kept unchanged each generation"),
        Param("tournament", 3, Interval(1, 1000, integer=True), "tournament size"),
        Param("crossover_prob", 0.9, Interval(0.0, 1.0), "probability that a pair of parents is recombined"),
        Param("eta_crossover", 15.0, Interval(0.0, 1000.0), "SBX distribution index"),
        Param("mutation_prob", None, Interval(0.0, 1.0),
              "per-gene probability of polynomial mutation (default: 1/genes, at least 0.05)"),
        Param("eta_mutation", 20.0, Interval(0.0, 1000.0), "polynomial-mutation distribution index"),
        Param("choice_prob", None, Interval(0.0, 1.0),
              "per-gene probability that a choice gene is resampled (default: mutation_prob)"),
    )

    def _derived_params(self, params: dict[str, Any]) -> dict[str, Any]:
        m = params["mutation_prob"]
        m = float(max(1.0 / self.space.dim, 0.05) if m is None else m)
        c = float(m if params["choice_prob"] is None else params["choice_prob"])
        floats = ("crossover_prob", "eta_crossover", "eta_mutation")
        return {"mutation_prob": m, "choice_prob": c, **{k: float(params[k]) for k in floats}}

    def _check_params(self) -> None:
        if self.elite >= self.population:
            raise ConfigError(f"ga: elite ({self.elite}) must be smaller than population ({self.population})")

    def _setup(self) -> None:
        self.pop: np.ndarray | None = None       # (P, dim), sorted best first
        self.pop_scores: np.ndarray | None = None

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
            a, b = tournament(self.pop_scores, 2, self.tournament, self.rng)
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

    def _refresh_genomes(self) -> list[np.ndarray]:
        # The elites are the only scores the next tell carries over from the old draw.
        return [] if self.pop is None else list(self.pop[: min(self.elite, len(self.pop))])

    def _refreshed(self, scores: np.ndarray) -> None:
        if self.pop is not None and len(scores):
            k = len(scores)
            self.pop_scores = self.pop_scores.copy()
            self.pop_scores[:k] = scores
            order = np.argsort(self.pop_scores[:k], kind="stable")
            self.pop[:k], self.pop_scores[:k] = self.pop[:k][order], self.pop_scores[:k][order]

    def _internal_state(self) -> dict[str, Any]:
        return {"pop": as_list(self.pop), "pop_scores": as_list(self.pop_scores)}

    def _load_internal_state(self, state: dict[str, Any]) -> None:
        self.pop, self.pop_scores = as_array(state["pop"]), as_array(state["pop_scores"])
