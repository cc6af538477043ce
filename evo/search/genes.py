"""The generic gene space every strategy searches (thesis: "Finding optimal algorithm
settings"; SPEC §6; docs/search.md "The space").

A :class:`GeneSpace` is an ordered tuple of :class:`Gene`; it knows genome checks, unit
coordinates and sampling, and nothing of what the genes mean: an estimator family's codec
(for the climber, :mod:`evo.estimator.climber.space`) turns genomes into configs and back.

**Genomes are in natural units** (a float64 per gene): ``log`` and ``real`` genes hold the
value itself (``0.05``, not its logarithm), ``int`` genes an integral float, ``choice`` genes
the index into their ``choices``. Natural values let a codec round-trip a config exactly
(``10 ** log10(0.05)`` is not ``0.05`` in floating point). Operators work in **unit
coordinates** instead (:meth:`GeneSpace.to_unit` / :meth:`GeneSpace.from_unit`: log genes
uniform in ``log10``, ints and choices in equal-width bins): every point of [0, 1]^dim is a
valid genome.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, Sequence

import numpy as np

from evo.search import portable

from evo.errors import ConfigError

GeneKind = Literal["log", "real", "int", "choice"]


@dataclass(frozen=True)
class Gene:
    """One coordinate of a genome.

    Attributes:
        name: a dotted name, e.g. "dynamic.weight", "smooth0.components.3".
        kind: "log", "real", "int" or "choice" (see the module docstring).
        low, high: the closed range of log/real/int genes (natural units).
        choices: the values of a choice gene; its genome value is an index.
    """

    name: str
    kind: GeneKind
    low: float = 0.0
    high: float = 1.0
    choices: tuple[Any, ...] = ()

    @property
    def categorical(self) -> bool:
        return self.kind == "choice"

    @property
    def n_choices(self) -> int:
        return len(self.choices)

    def contains(self, v: float) -> bool:
        if not math.isfinite(v):
            return False
        if self.kind == "choice":
            return v == int(v) and 0 <= v < len(self.choices)
        if self.kind == "int" and v != int(v):
            return False
        return self.low <= v <= self.high

    def to_unit(self, v: np.ndarray) -> np.ndarray:
        if self.kind == "log":
            lo, hi = math.log10(self.low), math.log10(self.high)
            return (portable.log10(v) - lo) / (hi - lo)
        if self.kind == "real":
            return (v - self.low) / (self.high - self.low)
        if self.kind == "int":
            return (v - self.low + 0.5) / (self.high - self.low + 1.0)
        return (v + 0.5) / len(self.choices)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        u = np.clip(u, 0.0, 1.0)
        if self.kind == "log":
            lo, hi = math.log10(self.low), math.log10(self.high)
            # The clip keeps a rounding error of 10**x from leaving the range.
            return np.clip(portable.power(10.0, lo + u * (hi - lo)), self.low, self.high)
        if self.kind == "real":
            return np.clip(self.low + u * (self.high - self.low), self.low, self.high)
        if self.kind == "int":
            return np.minimum(self.low + np.floor(u * (self.high - self.low + 1.0)), self.high)
        return np.minimum(np.floor(u * len(self.choices)), len(self.choices) - 1.0)


@dataclass(frozen=True)
class GeneSpace:
    """An ordered set of genes: what strategies, operators and the hall of fame see."""

    genes: tuple[Gene, ...]
    #: Choice genes that switch between structurally different estimators (the climber's
    #: ``climber.stateless``): the continuous genes tuned for one value do not transfer to
    #: another, so the ``niche`` strategy searches each value apart (docs/search.md "Niches").
    niche: tuple[str, ...] = ()
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [g.name for g in self.genes]
        if len(set(names)) != len(names):
            raise ConfigError(f"a gene space names each gene once, got {names}")
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(names)})
        for n in self.niche:
            if n not in self._index or not self.genes[self._index[n]].categorical:
                raise ConfigError(f"niche gene {n!r} is not a choice gene of this space")

    @property
    def dim(self) -> int:
        return len(self.genes)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.genes)

    def index(self, name: str) -> int:
        return self._index[name]

    def gene(self, name: str) -> Gene:
        return self.genes[self._index[name]]

    @property
    def categorical(self) -> np.ndarray:
        """Boolean mask of the choice genes."""
        return np.array([g.categorical for g in self.genes], dtype=bool)

    @property
    def n_choices(self) -> np.ndarray:
        """Choices per gene (0 for numeric genes)."""
        return np.array([g.n_choices if g.categorical else 0 for g in self.genes], dtype=float)

    def check_genome(self, genome: Sequence[float]) -> np.ndarray:
        """``genome`` as a float array; :class:`ConfigError` naming the gene if it is off the space."""
        g = np.asarray(genome, dtype=float)
        if g.shape != (self.dim,):
            raise ConfigError(f"a genome of this space has {self.dim} genes, got shape {g.shape}")
        for gene, v in zip(self.genes, g):
            if not gene.contains(float(v)):
                raise ConfigError(f"gene {gene.name}: {float(v)!r} is outside the space")
        return g

    def to_unit(self, genome: np.ndarray) -> np.ndarray:
        """Genome(s) (..., dim) to unit coordinates in [0, 1]."""
        g = np.asarray(genome, dtype=float)
        return np.stack([gene.to_unit(g[..., i]) for i, gene in enumerate(self.genes)], axis=-1)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Unit coordinates (..., dim) to genome(s): any point of [0, 1]^dim is a valid genome."""
        u = np.asarray(u, dtype=float)
        return np.stack([gene.from_unit(u[..., i]) for i, gene in enumerate(self.genes)], axis=-1)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` genomes uniform in unit coordinates (log-uniform for log genes)."""
        return self.from_unit(rng.random((n, self.dim)))
