"""Random search: genomes drawn uniformly in the space's unit coordinates (log-uniform
weights). The baseline every other strategy must beat at an equal evaluation budget
(docs/search.md "Strategies"); it also shows the :class:`Strategy` interface carries a
second method unchanged.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from evo.search.base import Strategy, int_in
from evo.search.space import SearchSpace


class RandomSearch(Strategy):
    """Uniform random sampling.

    Args:
        space: the search space.
        population: genomes per ask (a "generation", for the run's history).
        seed: the random generator's seed.
        seeds: genomes returned first (e.g. the hand-set configs).
        hall_of_fame: distinct best genomes kept.
    """

    name = "random"
    _parameter_constraints = {"population": int_in(1, 100_000)}

    def __init__(self, space: SearchSpace, population: int = 24, seed: int = 0,
                 seeds: Sequence[np.ndarray] = (), hall_of_fame: int = 10) -> None:
        super().__init__(space, seed, hall_of_fame)
        self._validate_params({"population": population})
        self.population = population
        self.seeds = np.array([space.check_genome(s) for s in seeds], dtype=float).reshape(-1, space.dim)
        self._seeds_used = 0

    def params(self) -> dict[str, Any]:
        return {**super().params(), "population": self.population,
                "seeds": [list(map(float, s)) for s in self.seeds]}

    def _batch_size(self) -> int:
        return self.population

    def _internal_ask(self, n: int) -> np.ndarray:
        seeds = self.seeds[self._seeds_used:self._seeds_used + n]
        self._seeds_used += len(seeds)
        rest = self.space.sample(n - len(seeds), self.rng)
        return np.concatenate([seeds, rest]) if len(seeds) else rest

    def _internal_tell(self, genomes: np.ndarray, scores: np.ndarray) -> None:
        pass  # nothing to learn: the hall of fame (in the base class) keeps the best

    def _internal_state(self) -> dict[str, Any]:
        return {"seeds_used": self._seeds_used}

    def _load_internal_state(self, state: dict[str, Any]) -> None:
        self._seeds_used = int(state["seeds_used"])
