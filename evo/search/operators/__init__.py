"""Genetic operators, one small module each (SPEC §6; docs/search.md "Operators"):
:mod:`.selection`, :mod:`.crossover`, :mod:`.mutation`, :mod:`.termination`.

Every operator is a pure function of its inputs and a ``numpy.random.Generator``; real,
log and integer genes are handled in the space's unit coordinates, choice genes by index.
"""

from evo.search.operators.crossover import mixed_crossover, sbx, uniform_choice
from evo.search.operators.mutation import mixed_mutation, polynomial, resample_choice
from evo.search.operators.selection import tournament
from evo.search.operators.termination import (
    MaxGenerations, Stagnation, Termination, TerminationState, TimeBudget, any_of,
)

__all__ = ["mixed_crossover", "sbx", "uniform_choice", "mixed_mutation", "polynomial", "resample_choice",
           "tournament", "MaxGenerations", "Stagnation", "Termination", "TerminationState", "TimeBudget",
           "any_of"]
