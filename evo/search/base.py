"""The strategy interface every search method implements (thesis: "Finding optimal algorithm
settings"; SPEC §6; docs/search.md "Strategies").

The public life of a strategy is fixed here, in the base class:

    genomes = strategy.ask(n)          # n genomes to evaluate
    strategy.tell(genomes, scores)     # their scores (lower is better), same order

Subclasses fill in ``_internal_ask`` / ``_internal_tell`` (and ``_internal_state`` /
``_load_internal_state`` for their own state, as plain JSON data). The base class checks the
contract (one ``tell`` per ``ask``, the same genomes back, one score each), keeps the hall of
fame and the counters, and owns the ONE ``numpy.random.Generator`` all randomness goes
through, so :meth:`Strategy.state_dict` (which holds ``rng.bit_generator.state``) captures
everything a continuation depends on, as plain data (lists, numbers, strings).

Each strategy declares its parameters once, in ``parameters`` (:class:`Param`: name,
default, :mod:`evo.schema` constraint, help). Validation, :meth:`Strategy.params`, the
``evo evolve`` flags and the per-strategy table of a run's ``settings.toml`` all come from
that declaration. A strategy sees only a :class:`~evo.search.genes.GeneSpace`; what "the
same genome" means for the hall of fame is a ``key`` function handed in (an estimator
family's codec provides it).
"""

from __future__ import annotations

import copy
import json
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import Any, Callable, ClassVar, Sequence

import numpy as np

from evo.errors import ConfigError
from evo.schema import Constraint, Interval, check_value
from evo.search.genes import GeneSpace


@dataclass(frozen=True)
class Param:
    """A strategy parameter, declared once.

    Attributes:
        name: the keyword (and ``--name-with-dashes`` flag, and settings key).
        default: its value when not given; None: derived by the strategy (e.g. from the space).
        constraint: what a given value must be.
        help: one line for ``--help`` and the docs.
    """

    name: str
    default: Any
    constraint: Constraint
    help: str

    @property
    def type(self) -> type:
        return int if isinstance(self.constraint, Interval) and self.constraint.integer else float


#: Parameters every strategy takes (given by the run, not by a strategy's table).
BASE_PARAMETERS: tuple[Param, ...] = (
    Param("seed", 0, Interval(0, 2**63 - 1, integer=True), "the seed of the strategy's random generator"),
    Param("hall_of_fame", 10, Interval(1, 10_000, integer=True), "distinct best genomes kept"),
)


# --- hall of fame -----------------------------------------------------------------------

@dataclass(frozen=True)
class Entry:
    """A genome in the hall of fame: its score, where it was first seen, and its meaning."""

    score: float
    genome: tuple[float, ...]
    generation: int
    index: int
    key: str
    #: On how many training draws ``score`` is the mean (1 but with ``--refresh``).
    draws: int = 1


def running_mean(mean: float, n: int, value: float) -> float:
    """The mean of ``n`` values and one more: the one arithmetic the hall of fame and the
    run-folder checks (evo/search/verify.py) use, so both get the same bits."""
    return (mean * n + value) / (n + 1)


def exact_key(genome: Sequence[float]) -> str:
    """The default meaning of a genome: its exact values."""
    return repr(tuple(float(v) for v in genome))


class HallOfFame:
    """The best ``size`` distinct genomes ever told, with their scores.

    "Distinct" is by ``key(genome)`` (for an estimator's codec: the decoded config, so two
    genomes that differ only in a dormant gene are the same entry). Ties keep the earlier
    entry first.
    """

    def __init__(self, size: int = 10, key: Callable[[Sequence[float]], str] = exact_key) -> None:
        self.size, self.key = size, key
        self.entries: list[Entry] = []

    def update(self, genomes: Sequence[np.ndarray], scores: Sequence[float], generation: int,
               complete: Sequence[bool] | None = None) -> None:
        """Take the ``complete`` genomes (default: all) of a generation; indices stay theirs."""
        known = {e.key for e in self.entries}
        for i, (g, s) in enumerate(zip(genomes, scores)):
            if complete is not None and not complete[i]:
                continue
            if self.entries and len(self.entries) >= self.size and not s < self.entries[-1].score:
                continue
            key = self.key(g)
            if key in known:
                continue
            known.add(key)
            self.entries.append(Entry(float(s), tuple(float(v) for v in g), generation, i, key))
            # Stable sort: ties keep insertion order.
            self.entries.sort(key=lambda e: e.score)
            if len(self.entries) > self.size:
                known.discard(self.entries.pop().key)

    def rescore(self, scores: Sequence[float]) -> list[tuple[int, int, float]]:
        """One more training draw's scores of the entries, in their order: each entry's score
        becomes its mean over the draws it was scored on (:func:`running_mean`), and the hall
        is sorted again (stable: ties keep the earlier order). A NaN score counts as +inf.
        Returns (generation, index, score on the new draw) of each entry, in the old order."""
        if len(scores) != len(self.entries):
            raise ValueError(f"rescore() needs one score per entry: {len(self.entries)} entries, {len(scores)} scores")
        out, told = [], []
        for e, s in zip(self.entries, scores):
            s = math.inf if math.isnan(s) else float(s)
            out.append(replace(e, score=running_mean(e.score, e.draws, s), draws=e.draws + 1))
            told.append((e.generation, e.index, s))
        self.entries = sorted(out, key=lambda e: e.score)
        return told

    @property
    def best(self) -> Entry | None:
        return self.entries[0] if self.entries else None

    @property
    def bar(self) -> float:
        """The score a genome must beat to enter (inf while the hall is not full)."""
        return self.entries[-1].score if len(self.entries) >= self.size else math.inf

    def state(self) -> list[list[Any]]:
        return [[e.score, list(e.genome), e.generation, e.index, e.key] for e in self.entries]

    def draws(self) -> list[int]:
        return [e.draws for e in self.entries]

    def load(self, state: list[Any], draws: Sequence[int] | None = None) -> None:
        draws = [1] * len(state) if draws is None else list(draws)
        self.entries = [Entry(float(s), tuple(float(v) for v in g), int(gen), int(i), str(k), int(d))
                        for (s, g, gen, i, k), d in zip(state, draws)]


def as_list(a: np.ndarray | None) -> list | None:
    """A numpy array as nested lists of Python numbers (JSON data), or None."""
    return None if a is None else np.asarray(a).tolist()


def as_array(v: Any) -> np.ndarray | None:
    return None if v is None else np.array(v, dtype=float)


def plain(data: Any) -> Any:
    """``data`` as it reads back from JSON (tuples become lists), for comparisons."""
    return json.loads(json.dumps(data))


# --- the interface ----------------------------------------------------------------------

class Strategy(ABC):
    """A search strategy over a :class:`GeneSpace` (see the module docstring).

    Args:
        space: the gene space.
        seed: the seed of the strategy's one random generator.
        hall_of_fame: how many distinct best genomes to keep.
        seeds: genomes asked first (e.g. the hand-set configs), in order.
        key: what makes two genomes the same for the hall of fame.
        **params: the strategy's declared ``parameters``.
    """

    #: Short name, used in settings files, checkpoints and ``--strategy``.
    name: ClassVar[str] = "strategy"
    #: One line for ``evo evolve --help``.
    summary: ClassVar[str] = ""
    #: The strategy's own parameters.
    parameters: ClassVar[tuple[Param, ...]] = ()
    #: "generation": ``ask()`` should be called with :attr:`batch_size`; "any": any ``n`` works.
    batch_sizes: ClassVar[str] = "generation"
    #: Whether several ``ask`` may be outstanding before their ``tell`` (none here yet).
    parallel_asks: ClassVar[bool] = False

    def __init__(self, space: GeneSpace, seed: int = 0, hall_of_fame: int = 10, seeds: Sequence[Any] = (),
                 key: Callable[[Sequence[float]], str] = exact_key, **params: Any) -> None:
        check_params(BASE_PARAMETERS, {"seed": seed, "hall_of_fame": hall_of_fame}, self.name)
        self.space = space
        self.seed, self.hall_of_fame_size = seed, hall_of_fame
        self._params = resolve_params(type(self), params)
        self._params.update(self._derived_params(self._params))
        for p, value in self._params.items():
            setattr(self, p, value)
        self._check_params()
        self.seeds = np.array([space.check_genome(s) for s in seeds], dtype=float).reshape(-1, space.dim)
        self.rng = np.random.default_rng(seed)
        self.hall = HallOfFame(hall_of_fame, key)
        self.generation = 0          # completed ask/tell rounds
        self.evaluations = 0         # genomes told
        self.reevaluations = 0       # genomes scored again on a new training draw (refresh)
        #: the last refresh's hall scores, (generation, index, score), for rescores.csv
        self.rescored: list[tuple[int, int, float]] = []
        self._pending: np.ndarray | None = None
        self._setup()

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

    def tell(self, genomes: Sequence[np.ndarray], scores: Sequence[float],
             complete: Sequence[bool] | None = None) -> None:
        """The scores of the genomes of the last ``ask``, in the same order. A NaN score
        counts as +inf (the worst). ``complete`` (default: all) marks the genomes scored on
        every scenario; the others (stopped by racing, their score a ranking key) are
        learnt from but kept out of the hall of fame."""
        if self._pending is None:
            raise RuntimeError("tell() without ask(): ask for genomes first")
        g = np.asarray(genomes, dtype=float)
        if g.shape != self._pending.shape or not np.array_equal(g, self._pending):
            raise ValueError("tell() must get back exactly the genomes of the last ask(), in order")
        s = np.asarray(scores, dtype=float)
        if s.shape != (len(g),):
            raise ValueError(f"tell() needs one score per genome: {len(g)} genomes, {s.size} scores")
        s = np.where(np.isnan(s), np.inf, s)
        if complete is not None and len(complete) != len(g):
            raise ValueError(f"tell() needs one complete flag per genome: {len(g)} genomes, {len(complete)} flags")
        # Hall-of-fame generations are 1-based, as in the run's CSV files.
        self.hall.update(list(g), list(s), self.generation + 1, None if complete is None else list(complete))
        self._internal_tell(g, s)
        self._pending = None
        self.generation += 1
        self.evaluations += len(g)

    def refresh(self, score: Callable[[list[np.ndarray]], Sequence[float]]) -> int:
        """The training scenarios were drawn afresh (``evo evolve --refresh``): score the hall
        of fame again on them (each entry's score becomes its mean over the draws it has seen)
        and whatever the strategy keeps with a score across generations (the GA's elites),
        with ``score`` (genomes -> scores on the new draw). Returns how many genomes it scored;
        they count in :attr:`reevaluations`, not :attr:`evaluations`."""
        hall = [np.array(e.genome, dtype=float) for e in self.hall.entries]
        own = [np.asarray(g, dtype=float) for g in self._refresh_genomes()]
        if not hall and not own:
            return 0
        scores = [float(v) for v in score(hall + own)]
        if len(scores) != len(hall) + len(own):
            raise ValueError(f"refresh() needs one score per genome: {len(hall) + len(own)} genomes, {len(scores)} scores")
        self.rescored = self.hall.rescore(scores[:len(hall)])
        s = np.asarray(scores[len(hall):], dtype=float)
        self._refreshed(np.where(np.isnan(s), np.inf, s))
        self.reevaluations += len(scores)
        return len(scores)

    @property
    def best(self) -> Entry | None:
        return self.hall.best

    def params(self) -> dict[str, Any]:
        """Every parameter (resolved), the seeds and the base parameters: what a checkpoint
        must have been made with."""
        return {"seed": self.seed, "hall_of_fame": self.hall_of_fame_size, **self._params,
                "seeds": [list(map(float, s)) for s in self.seeds]}

    def state_dict(self) -> dict[str, Any]:
        """Everything a continuation depends on, as plain JSON data."""
        return {
            "strategy": self.name,
            "params": plain(self.params()),
            "rng": copy.deepcopy(self.rng.bit_generator.state),
            "generation": self.generation,
            "evaluations": self.evaluations,
            "pending": as_list(self._pending),
            "hall": self.hall.state(),
            "internal": self._internal_state(),
            **({"reevaluations": self.reevaluations, "hall_draws": self.hall.draws()} if self.reevaluations else {}),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from a :meth:`state_dict` of a strategy built with the same parameters."""
        if state.get("strategy") != self.name:
            raise ConfigError(f"checkpoint is of strategy {state.get('strategy')!r}, not {self.name!r}")
        if plain(state["params"]) != plain(self.params()):
            raise ConfigError(f"checkpoint parameters {state['params']} differ from {plain(self.params())}")
        self.rng.bit_generator.state = copy.deepcopy(state["rng"])
        self.generation = int(state["generation"])
        self.evaluations = int(state["evaluations"])
        self._pending = as_array(state["pending"])
        # Written only by a run that refreshed its training draws (older checkpoints have neither).
        self.reevaluations = int(state.get("reevaluations", 0))
        self.hall.load(state["hall"], state.get("hall_draws"))
        self._load_internal_state(state["internal"])

    # for subclasses ---------------------------------------------------------------------

    def _derived_params(self, params: dict[str, Any]) -> dict[str, Any]:
        """Values of parameters declared with default None (derived, e.g. from the space)."""
        return {}

    def _check_params(self) -> None:
        """Checks across parameters (raise :class:`ConfigError`)."""

    def _setup(self) -> None:
        """Initial internal state."""

    @abstractmethod
    def _batch_size(self) -> int: ...

    @abstractmethod
    def _internal_ask(self, n: int) -> np.ndarray:
        """``n`` genomes, shape (n, dim); draw randomness only from ``self.rng``."""

    @abstractmethod
    def _internal_tell(self, genomes: np.ndarray, scores: np.ndarray) -> None:
        """Learn from the scores (NaN already mapped to +inf)."""

    def _refresh_genomes(self) -> Sequence[np.ndarray]:
        """Genomes the strategy keeps with a score across generations, to be scored again on
        a new training draw (default: none; CMA-ES ranks each generation on its own)."""
        return ()

    def _refreshed(self, scores: np.ndarray) -> None:
        """The new draw's scores of :meth:`_refresh_genomes`, in order."""

    def _internal_state(self) -> dict[str, Any]:
        return {}

    def _load_internal_state(self, state: dict[str, Any]) -> None:
        pass


def check_params(declared: Sequence[Param], values: dict[str, Any], owner: str) -> None:
    """Each value against its declaration: ``"<owner>: <name> must be ..., got ..."``."""
    by_name = {p.name: p for p in declared}
    for name, value in values.items():
        if name not in by_name:
            raise ConfigError(f"{owner}: unknown parameter {name!r} (known: {', '.join(by_name) or 'none'})")
        if value is not None or by_name[name].default is not None:
            check_value(value, by_name[name].constraint, f"{owner}: {name}")


def resolve_params(cls: type[Strategy], given: dict[str, Any]) -> dict[str, Any]:
    """The declared parameters of ``cls`` with ``given`` checked and defaults filled in."""
    check_params(cls.parameters, given, cls.name)
    return {p.name: given.get(p.name, p.default) for p in cls.parameters}
