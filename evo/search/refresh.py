"""Fresh training scenarios every few generations: a search that cannot tune to the few
scenarios it sees (issue 28 item 2; thesis: "Finding optimal algorithm settings"; SPEC §6;
docs/search.md "Refresh").

With ``evo evolve --refresh K``, generation g (0-based) is scored on training *draw* g // K:
draw 0 is the run's training set, draw d >= 1 the same set (regimes, count, duration, noise,
gyros) with fresh seeds (:func:`evo.fitness.scenarios.redrawn`). The fitness is then noisy
from one draw to the next, and is handled as such: at the first generation of each new draw,
before its candidates are told, :meth:`evo.search.base.Strategy.refresh` scores the hall of
fame again on the new draw, each score a row of ``rescores.csv`` (each entry's score becomes
its mean over the draws it has seen, so an entry that was lucky on one draw sinks), and
whatever the strategy carries over with a score (the GA's elites). ``evo export`` takes the
hall's best by that mean.

Everything here is a pure function of the settings and the generation number, so a run is
the same for any ``n_jobs`` and backend and after a resume (the strategy's state, with each
hall entry's draw count, is in the checkpoint).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from evo.fitness.scenarios import redrawn
from evo.search.base import Strategy
from evo.search.folder import csv_line

#: Scores genomes on given scenarios: (genomes, specs) -> one score each.
ScoreOn = Callable[[list[np.ndarray], Sequence[Any]], list[float]]


class Draws:
    """The training draws of a run.

    Args:
        specs: the run's training set (draw 0).
        refresh: generations per draw (0: one draw, the set itself, for the whole run).
    """

    def __init__(self, specs: Sequence[Any], refresh: int = 0) -> None:
        self.base, self.refresh = list(specs), int(refresh)
        self._cache: tuple[int, list[Any]] = (0, self.base)
        #: the last refresh: (generation number, draw, (generation, index, score) per hall entry)
        self.rescored: tuple[int, int, list[tuple[int, int, float]]] = (0, 0, [])

    def draw(self, generation: int) -> int:
        """The draw generation ``generation`` (0-based) is scored on."""
        return generation // self.refresh if self.refresh else 0

    def specs(self, draw: int) -> list[Any]:
        """Draw ``draw``'s scenarios (the last one asked is kept)."""
        if self._cache[0] != draw:
            self._cache = (draw, redrawn(self.base, draw))
        return self._cache[1]

    def new_draw(self, generation: int) -> bool:
        """Whether generation ``generation`` is the first of a draw after the first."""
        return generation > 0 and self.draw(generation) != self.draw(generation - 1)

    def before(self, strategy: Strategy, score_on: ScoreOn) -> list[Any]:
        """The scenarios of the generation ``strategy`` is about to be told; at a new draw
        the strategy's hall and elites are scored on it first (:meth:`Strategy.refresh`)."""
        specs = self.specs(self.draw(strategy.generation))
        if self.new_draw(strategy.generation):
            strategy.refresh(lambda genomes: score_on(genomes, specs))
            self.rescored = (strategy.generation + 1, self.draw(strategy.generation), list(strategy.rescored))
        return specs

    def rows(self, loop: Any, gen: Any) -> list[str]:
        """rescores.csv's lines of generation ``gen`` (a :class:`evo.search.loop.Callback`
        row function): the hall's scores on the draw that began with it, if one did."""
        number, draw, told = self.rescored
        if number != gen.number:
            return []
        return [csv_line([number, draw, g, i, s]) for g, i, s in told]


__all__ = ["Draws", "ScoreOn"]
