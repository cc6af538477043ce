"""When a search stops (docs/search.md "Termination"): after a number of generations, a
wall-clock budget, or a number of generations without improvement of the best score.

A criterion looks at a :class:`TerminationState` (plain numbers, saved in checkpoints so a
resumed run stops where the uninterrupted one would; the wall clock is of course not
reproducible, so a time-budget stop is the one criterion that can differ between runs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class TerminationState:
    """Attributes:
        generation: completed generations.
        elapsed_s: wall time of the whole run so far (over resumes).
        best: the best score so far.
        best_generation: the generation (0-based) in which ``best`` was first reached.
        last_generation_s: wall time of the last generation (for "would the next one fit").
    """

    generation: int
    elapsed_s: float
    best: float = math.inf
    best_generation: int = -1
    last_generation_s: float = 0.0


class Termination(Protocol):
    def done(self, state: TerminationState) -> str | None:
        """A reason to stop, or None to go on."""


@dataclass(frozen=True)
class MaxGenerations:
    generations: int

    def done(self, state: TerminationState) -> str | None:
        return f"{self.generations} generations done" if state.generation >= self.generations else None


@dataclass(frozen=True)
class TimeBudget:
    """Stop when the elapsed time plus one more generation would pass ``seconds``."""

    seconds: float

    def done(self, state: TerminationState) -> str | None:
        if state.generation > 0 and state.elapsed_s + state.last_generation_s > self.seconds:
            return f"time budget of {self.seconds:g} s reached"
        return None


@dataclass(frozen=True)
class Stagnation:
    """Stop after ``generations`` generations without a better best score."""

    generations: int

    def done(self, state: TerminationState) -> str | None:
        if state.best_generation >= 0 and state.generation - 1 - state.best_generation >= self.generations:
            return f"no improvement in {self.generations} generations"
        return None


@dataclass(frozen=True)
class AnyOf:
    criteria: tuple[Termination, ...]

    def done(self, state: TerminationState) -> str | None:
        for c in self.criteria:
            reason = c.done(state)
            if reason:
                return reason
        return None


def any_of(generations: int | None = None, time_budget: float | None = None,
           stagnation: int | None = None) -> AnyOf:
    """The usual combination; ``None`` or 0 leaves a criterion out."""
    criteria: list[Termination] = []
    if generations:
        criteria.append(MaxGenerations(generations))
    if time_budget:
        criteria.append(TimeBudget(time_budget))
    if stagnation:
        criteria.append(Stagnation(stagnation))
    return AnyOf(tuple(criteria))
