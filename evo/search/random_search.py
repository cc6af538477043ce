"""Random search: genomes drawn uniformly in the space's unit coordinates (log-uniform
weights). The baseline every other strategy must beat at an equal evaluation budget
(docs/search.md "Strategies"); it also shows the :class:`Strategy` interface carries a
second method unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from evo.schema import Interval
from evo.search.base import Param, Strategy


class RandomSearch(Strategy):
    """Uniform random sampling: the seeds first, then uniform draws, ``population`` per ask."""

    name = "random"
    summary = "uniform random sampling in unit coordinates: the baseline every strategy must beat"
    parameters = (Param("population", 32, Interval(1, 100_000, integer=True), "genomes per generation"),)
    batch_sizes = "any"

    def _setup(self) -> None:
        self._seeds_used = 0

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
