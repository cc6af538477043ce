"""The strategy interface every search method implements (thesis: "Finding optimal algorithm
settings"; SPEC §6; docs/search.md "Strategies").

The public life of a strategy is fixed here, in the base class:

    genomes = strategy.ask(n)          # n genomes to evaluate
    strategy.tell(genomes, scores)     # their scores (lower is better), same order

Subclasses fill in ``_internal_ask`` / ``_internal_tell`` (and ``_internal_state`` /
``_load_internal_state`` for their own state). The base class checks the contract (one
``tell`` per ``ask``, the same genomes back, one score each), keeps the hall of fame and
the counters, and owns the ONE ``numpy.random.Generator`` all randomness goes through, so
``state_dict()`` (which holds ``rng.bit_generator.state``) captures everything a
continuation depends on: a strategy restored from it asks exactly what the original would.

Parameters are validated declaratively: each subclass lists its parameters and their
checkers in ``_parameter_constraints``; :meth:`Strategy._validate_params` runs them all.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Sequence

import numpy as np

from evo.errors import ConfigError
from evo.search.space import SearchSpace


# --- declarative parameter checks -------------------------------------------------------

def int_in(lo: int, hi: float = math.inf) -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or not lo <= v <= hi:
            return f"must be an integer in [{lo}, {hi:g}], got {v!r}"
        return None
    return check


def float_in(lo: float, hi: float) -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not (math.isfinite(v) and lo <= v <= hi):
            return f"must be a number in [{lo:g}, {hi:g}], got {v!r}"
        return None
    return check


# --- hall of fame -----------------------------------------------------------------------

@dataclass(frozen=True)
class Entry:
    """A genome in the hall of fame: its score, where it was first seen, and its meaning."""

    score: float
    genome: tuple[float, ...]
    generation: int
    index: int
    key: str


class HallOfFame:
    """The best ``size`` distinct genomes ever told, with their scores.

    "Distinct" is by decoded config (:meth:`SearchSpace.key`): two genomes that differ only
    in a dormant gene are the same entry. Ties keep the earlier entry first.
    """

    def __init__(self, space: SearchSpace, size: int = 10) -> None:
        self.space, self.size = space, size
        self.entries: list[Entry] = []

    def update(self, genomes: Sequence[np.ndarray], scores: Sequence[float], generation: int) -> None:
        known = {e.key for e in self.entries}
        for i, (g, s) in enumerate(zip(genomes, scores)):
            if self.entries and len(self.entries) >= self.size and not s < self.entries[-1].score:
                continue
            key = self.space.key(g)
            if key in known:
                continue
            known.add(key)
            self.entries.append(Entry(float(s), tuple(float(v) for v in g), generation, i, key))
            # Stable sort: ties keep insertion order.
            self.entries.sort(key=lambda e: e.score)
            if len(self.entries) > self.size:
                known.discard(self.entries.pop().key)

    @property
    def best(self) -> Entry | None:
        return self.entries[0] if self.entries else None

    def state(self) -> list[tuple]:
        return [(e.score, e.genome, e.generation, e.index, e.key) for e in self.entries]

    def load(self, state: list[tuple]) -> None:
        self.entries = [Entry(float(s), tuple(g), int(gen), int(i), k) for s, g, gen, i, k in state]


# --- the interface ----------------------------------------------------------------------

class Strategy(ABC):
    """A search strategy over a :class:`SearchSpace` (see the module docstring).

    Args:
        space: the search space.
        seed: the seed of the strategy's one random generator.
        hall_of_fame: how many distinct best genomes to keep.
    """

    #: Short name, used in settings files and checkpoints.
    name: ClassVar[str] = "strategy"
    #: parameter -> checker returning an error message or None.
    _parameter_constraints: ClassVar[dict[str, Callable[[Any], str | None]]] = {
        "seed": int_in(0, 2**63 - 1),
        "hall_of_fame": int_in(1, 10_000),
    }

    def __init__(self, space: SearchSpace, seed: int = 0, hall_of_fame: int = 10) -> None:
        self.space = space
        self.seed = seed
        self.hall_of_fame_size = hall_of_fame
        self._validate_params({"seed": seed, "hall_of_fame": hall_of_fame})
        self.rng = np.random.default_rng(seed)
        self.hall = HallOfFame(space, hall_of_fame)
        self.generation = 0          # completed ask/tell rounds
        self.evaluations = 0         # genomes told
        self._pending: np.ndarray | None = None

    def _validate_params(self, params: dict[str, Any]) -> None:
        constraints = {**Strategy._parameter_constraints, **type(self)._parameter_constraints}
        for key, value in params.items():
            msg = constraints[key](value)
            if msg:
                raise ConfigError(f"{self.name}: {key} {msg}")

    # public, fixed ----------------------------------------------------------------------

    @property
    def batch_size(self) -> int:
        """How many genomes the next ``ask`` should request (a generation's size)."""
        return self._batch_size()

    def ask(self, n: int | None = None) -> list[np.ndarray]:
        """``n`` genomes to evaluate next (default: :attr:`batch_size`)."""
        if self._pending is not None:
            raise RuntimeError("ask() called twice: tell() the scores of the last ask() first")
        n = self.batch_size if n is None else n
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"ask(n) needs n >= 1, got {n!r}")
        genomes = np.asarray(self._internal_ask(int(n)), dtype=float)
        if genomes.shape != (n, self.space.dim):
            raise AssertionError(f"{self.name}._internal_ask returned shape {genomes.shape}")
        self._pending = genomes.copy()
        return [g.copy() for g in genomes]

    def tell(self, genomes: Sequence[np.ndarray], scores: Sequence[float]) -> None:
        """The scores of the genomes of the last ``ask``, in the same order. A NaN score
        counts as +inf (the worst)."""
        if self._pending is None:
            raise RuntimeError("tell() without ask(): ask for genomes first")
        g = np.asarray(genomes, dtype=float)
        if g.shape != self._pending.shape or not np.array_equal(g, self._pending):
            raise ValueError("tell() must get back exactly the genomes of the last ask(), in order")
        s = np.asarray(scores, dtype=float)
        if s.shape != (len(g),):
            raise ValueError(f"tell() needs one score per genome: {len(g)} genomes, {s.size} scores")
        s = np.where(np.isnan(s), np.inf, s)
        # Hall-of-fame generations are 1-based, as in the run's CSV files.
        self.hall.update(list(g), list(s), self.generation + 1)
        self._internal_tell(g, s)
        self._pending = None
        self.generation += 1
        self.evaluations += len(g)

    @property
    def best(self) -> Entry | None:
        return self.hall.best

    def state_dict(self) -> dict[str, Any]:
        """Everything a continuation depends on (plain data, numpy arrays and the RNG state)."""
        return {
            "strategy": self.name,
            "params": self.params(),
            "rng": copy.deepcopy(self.rng.bit_generator.state),
            "generation": self.generation,
            "evaluations": self.evaluations,
            "pending": None if self._pending is None else self._pending.copy(),
            "hall": self.hall.state(),
            "internal": self._internal_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from a :meth:`state_dict` of a strategy built with the same parameters."""
        if state.get("strategy") != self.name:
            raise ConfigError(f"checkpoint is of strategy {state.get('strategy')!r}, not {self.name!r}")
        if state["params"] != self.params():
            raise ConfigError(f"checkpoint parameters {state['params']} differ from {self.params()}")
        self.rng.bit_generator.state = copy.deepcopy(state["rng"])
        self.generation = int(state["generation"])
        self.evaluations = int(state["evaluations"])
        self._pending = None if state["pending"] is None else np.array(state["pending"], dtype=float)
        self.hall.load(state["hall"])
        self._load_internal_state(state["internal"])

    def params(self) -> dict[str, Any]:
        """The constructor parameters (for settings files and checkpoint checks)."""
        return {"seed": self.seed, "hall_of_fame": self.hall_of_fame_size}

    # for subclasses ---------------------------------------------------------------------

    @abstractmethod
    def _batch_size(self) -> int: ...

    @abstractmethod
    def _internal_ask(self, n: int) -> np.ndarray:
        """``n`` genomes, shape (n, dim); draw randomness only from ``self.rng``."""

    @abstractmethod
    def _internal_tell(self, genomes: np.ndarray, scores: np.ndarray) -> None:
        """Learn from the scores (NaN already mapped to +inf)."""

    def _internal_state(self) -> dict[str, Any]:
        return {}

    def _load_internal_state(self, state: dict[str, Any]) -> None:
        pass
