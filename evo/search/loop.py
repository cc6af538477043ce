"""The one generation loop of every search, with callbacks (thesis: "Finding optimal algorithm
settings"; SPEC §6; docs/search.md "The run loop").

:class:`RunLoop` asks the strategy, evaluates, tells, keeps the counters of
:class:`~evo.search.operators.termination.TerminationState` (elapsed time, best so far,
stagnation) and stops when its termination criterion says so. Everything else is a
:class:`Callback` (pymoo's design: callbacks instead of a second loop): the run folder's CSVs,
hall of fame and checkpoint (:mod:`evo.search.callbacks`), the progress bar, an in-memory
history for tests and benchmarks (:func:`search_in_memory`).

A callback's ``state()`` goes into the checkpoint and comes back through ``load(state)``
before ``on_start``; every ``load`` runs before any ``on_start``, so a callback that checks
files there checks everything before anything is changed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from evo.errors import EvoError, one_line
from evo.fitness.fitness import FitnessResult
from evo.search.base import Strategy
from evo.search.operators.termination import Termination, TerminationState, any_of
from evo.search.settings import generation_stats


@dataclass(frozen=True, eq=False)
class Generation:
    """What one generation gave: its number (1-based), genomes, results and statistics."""

    number: int
    genomes: list[np.ndarray]
    results: list[FitnessResult]
    scores: list[float]
    stats: tuple[float, float, float, float]   # best, mean, median, worst (of the fully scored)


class Callback:
    """Hooks of the run loop; every method is optional."""

    #: The key of this callback's state in a checkpoint (None: it has none).
    name: str | None = None

    def load(self, loop: "RunLoop", state: dict[str, Any]) -> None:
        """Check and take back this callback's checkpointed state (change no file here)."""

    def on_start(self, loop: "RunLoop") -> None:
        """Before the first generation (of this process)."""

    def on_generation(self, loop: "RunLoop", gen: Generation) -> None:
        """After each generation, in the order the callbacks were given."""

    def on_end(self, loop: "RunLoop") -> None:
        """After the last generation (also when the loop stops on an error)."""

    def state(self) -> dict[str, Any]:
        return {}


@dataclass
class RunLoop:
    """Runs ``strategy`` until ``termination`` holds.

    Args:
        strategy: the search strategy.
        evaluate: genomes -> results (in order); a pure function of the genomes.
        termination: when to stop.
        callbacks: see :class:`Callback`.
        track_hall: the best so far is the hall of fame's best rather than the lowest score
            told: with ``--refresh`` scores of different draws are not comparable, and the
            hall's is a mean over the draws its entries have seen (:mod:`evo.search.refresh`).
    """

    strategy: Strategy
    evaluate: Callable[[list[np.ndarray]], list[FitnessResult]]
    termination: Termination
    callbacks: Sequence[Callback] = ()
    track_hall: bool = False
    elapsed: float = 0.0
    best_so_far: float = math.inf
    best_generation: int = -1
    last_generation_s: float = 0.0
    reason: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def tstate(self) -> TerminationState:
        return TerminationState(self.strategy.generation, self.elapsed, self.best_so_far, self.best_generation,
                                self.last_generation_s)

    def state(self) -> dict[str, Any]:
        """The loop's own counters, as plain data."""
        return {"elapsed_s": self.elapsed, "best_so_far": self.best_so_far, "best_generation": self.best_generation,
                "last_generation_s": self.last_generation_s, "finished": self.reason}

    def load(self, checkpoint: dict[str, Any], source: str = "checkpoint") -> None:
        """Continue from a checkpoint (see :class:`~evo.search.callbacks.Checkpoint`); a
        checkpoint whose data is not what evo writes is one :class:`EvoError`."""
        try:
            self.strategy.load_state_dict(checkpoint["strategy"])
            loop = checkpoint["loop"]
            self.elapsed, self.best_so_far = float(loop["elapsed_s"]), float(loop["best_so_far"])
            self.best_generation = int(loop["best_generation"])
            self.last_generation_s = float(loop["last_generation_s"])
            states = {cb.name: checkpoint["callbacks"][cb.name] for cb in self.callbacks if cb.name is not None}
        except EvoError as exc:
            raise EvoError(f"{source}: {exc}") from None
        except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as exc:
            raise EvoError(f"{source}: checkpoint data is not what evo writes ({type(exc).__name__}: {one_line(exc)[:200]}); "
                           f"refusing to resume") from None
        for cb in self.callbacks:
            if cb.name is not None:
                cb.load(self, states[cb.name])

    def step(self) -> Generation:
        """One generation: ask, evaluate, tell, update the counters, run the callbacks."""
        t0 = time.monotonic()
        genomes = self.strategy.ask()
        results = list(self.evaluate(genomes))
        scores = [r.score for r in results]
        complete = [r.complete for r in results]
        self.strategy.tell(genomes, scores, complete)
        # Racing: the statistics are of the fully scored (a stopped one's score is a ranking key).
        full = [s for s, c in zip(scores, complete) if c]
        stats = generation_stats(full) if full else (math.nan,) * 4
        if self.track_hall:
            best = self.strategy.best.score if self.strategy.best is not None else math.inf
            if best < self.best_so_far:
                self.best_generation = self.strategy.generation - 1
            self.best_so_far = best  # may rise: a refresh scored the hall on a new draw
        elif stats[0] < self.best_so_far:
            self.best_so_far, self.best_generation = stats[0], self.strategy.generation - 1
        self.last_generation_s = time.monotonic() - t0
        self.elapsed += self.last_generation_s
        self.reason = self.termination.done(self.tstate())
        gen = Generation(self.strategy.generation, genomes, results, scores, stats)
        for cb in self.callbacks:
            cb.on_generation(self, gen)
        return gen

    def run(self) -> str | None:
        """Run until the termination criterion holds; the reason it gave."""
        self.reason = self.termination.done(self.tstate())
        for cb in self.callbacks:
            cb.on_start(self)
        try:
            while self.reason is None:
                self.step()
        finally:
            for cb in self.callbacks:
                cb.on_end(self)
        return self.reason


class InMemoryHistory(Callback):
    """The history rows (generation, evaluations, best, mean, median, worst, best_so_far)."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, ...]] = []

    def on_generation(self, loop: RunLoop, gen: Generation) -> None:
        best = min(self.rows[-1][-1], gen.stats[0]) if self.rows else gen.stats[0]
        self.rows.append((gen.number, loop.strategy.evaluations, *gen.stats, best))


def search_in_memory(strategy: Strategy, evaluator: Any, generations: int,
                     decode: Callable[[np.ndarray], Any]) -> list[tuple[float, ...]]:
    """A search without files (tests, benchmarks): the same loop with an in-memory history.

    Args:
        strategy: the strategy.
        evaluator: an :class:`~evo.search.parallel.Evaluator` (entered by the caller if parallel).
        generations: how many generations to run.
        decode: genome -> config (an estimator family's codec's ``decode``).
    """
    history = InMemoryHistory()
    RunLoop(strategy, lambda genomes: evaluator.evaluate([decode(g) for g in genomes]),
            any_of(generations=generations), [history]).run()
    return history.rows
