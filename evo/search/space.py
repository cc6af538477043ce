"""The search space: which settings of an :class:`EstimatorConfig` the search may change,
and how a flat genome maps to and from a config (thesis: "Finding optimal algorithm
settings", "Combining the error functions"; SPEC §5–6; docs/search.md "The space").

**Genomes are in natural units.** A genome is a float64 vector with one value per gene:

- ``log`` genes (term weights ``W_t``, per-component weights ``w_tn``, and optionally the
  climber's first step) hold the value itself (``0.05``), not its logarithm;
- ``real`` genes (continuous exponents) hold the value;
- ``int`` genes (halvings, passes) hold an integral float;
- ``choice`` genes (a term's on/off switch, categorical exponents, the dynamic term's
  alignment, ``stateless``) hold the index into their ``choices``.

Holding natural values (rather than ``log10`` values or [0, 1] coordinates) makes
``decode(encode(config)) == config`` exact for every representable config: ``10 **
log10(0.05)`` is not ``0.05`` in floating point, and the thesis's hand-set configs must
survive the round trip bit for bit. Operators work in **unit coordinates** instead
(:meth:`SearchSpace.to_unit` / :meth:`SearchSpace.from_unit`: log genes are uniform in
``log10``, ints and choices in equal-width bins), and only genes an operator actually
changed are mapped back, so untouched genes keep their exact values.

A term switched off decodes to weight 0; its weight gene is then dormant (encoded as the
geometric middle of the weight range) and its exponent and components still round-trip.
Settings that are not genes (joint bounds, start pose, and any climber setting given as a
single number) come from the space's fixed values; a config that differs there, or lies
outside a gene's range, is refused by :meth:`SearchSpace.encode` with a message naming the
gene.

A space is written and read as TOML (``--space FILE``), validated declaratively in
:data:`SPACE_SCHEMA`; every error is a :class:`ConfigError` naming the file and the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Sequence

import numpy as np
import tomli_w

from evo.arm.geometry import DEFAULT_LIMITS
from evo.atomic import atomic_write_text
from evo.errors import ConfigError
from evo.schema import check_bool, check_sections, first_item_error, is_number, number_in
from evo.estimator.config import (
    ALIGNMENTS, EXPONENT_RANGE, MAX_WEIGHT, N_COMPONENTS, TERMS, ClimberConfig, EstimatorConfig,
    TermConfig, to_dict,
)

SPACE_FORMAT = 1
GeneKind = Literal["log", "real", "int", "choice"]


@dataclass(frozen=True)
class Gene:
    """One coordinate of a genome.

    Attributes:
        name: "<section>.<setting>", e.g. "dynamic.weight", "smooth0.components.3".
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
            return (np.log10(v) - lo) / (hi - lo)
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
            return np.clip(10.0 ** (lo + u * (hi - lo)), self.low, self.high)
        if self.kind == "real":
            return np.clip(self.low + u * (self.high - self.low), self.low, self.high)
        if self.kind == "int":
            return np.minimum(self.low + np.floor(u * (self.high - self.low + 1.0)), self.high)
        return np.minimum(np.floor(u * len(self.choices)), len(self.choices) - 1.0)


# --- declarative validation of a space file ---------------------------------------------

def _positive_range(lo_limit: float, hi_limit: float):
    return number_in(lo_limit, hi_limit, lo_open=True)


def _closed_range(lo_limit: float, hi_limit: float):
    return number_in(lo_limit, hi_limit)


def _choice_list(item):
    def check(v: Any) -> str | None:
        if not isinstance(v, list) or len(v) < 2:
            return f"must be a list of at least 2 values, got {v!r}"
        if len(set(v)) != len(v):
            return f"must not repeat a value, got {v!r}"
        return first_item_error(v, item)
    return check


def _number_or_range(lo_limit: float, hi_limit: float, integer: bool):
    """A single number (fixed setting) or a [low, high] pair (a gene)."""
    def one(x: Any) -> str | None:
        if integer and (not isinstance(x, int) or isinstance(x, bool)):
            return f"must be an integer, got {x!r}"
        if not is_number(x):
            return f"must be a number, got {x!r}"
        if not lo_limit <= x <= hi_limit or (not integer and x == 0):
            return f"must be in {'[' if integer else '('}{lo_limit:g}, {hi_limit:g}], got {x!r}"
        return None

    def check(v: Any) -> str | None:
        if isinstance(v, list):
            if len(v) != 2:
                return f"a range is a [low, high] pair, got {v!r}"
            for x in v:
                msg = one(x)
                if msg:
                    return msg
            if not v[0] < v[1]:
                return f"range low must be below high, got {v!r}"
            return None
        return one(v)
    return check


def _enum(choices: tuple[Any, ...]):
    def check(v: Any) -> str | None:
        return None if v in choices and not (isinstance(v, bool) != isinstance(choices[0], bool)) \
            else f"must be one of {', '.join(map(repr, choices))}; got {v!r}"
    return check


def _stateless(v: Any) -> str | None:
    return None if isinstance(v, bool) or v == "search" else f'must be true, false or "search"; got {v!r}'


#: Section -> key -> (checker, required). Cross-key rules (low < high) are in _check_space.
SPACE_SCHEMA: dict[str, dict[str, tuple[Any, bool]]] = {
    "weights": {"low": (_positive_range(0.0, MAX_WEIGHT), True), "high": (_positive_range(0.0, MAX_WEIGHT), True),
                "off": (check_bool, True)},
    "exponents": {"low": (_closed_range(*EXPONENT_RANGE), False), "high": (_closed_range(*EXPONENT_RANGE), False),
                  "choices": (_choice_list(_closed_range(*EXPONENT_RANGE)), False)},
    "components": {"search": (check_bool, True), "low": (_positive_range(0.0, MAX_WEIGHT), False),
                   "high": (_positive_range(0.0, MAX_WEIGHT), False)},
    "dynamic": {"alignment": (_enum(("search", *ALIGNMENTS)), True)},
    "climber": {"first_step": (_number_or_range(0.0, 100.0, False), True),
                "halvings": (_number_or_range(0, 40, True), True),
                "passes": (_number_or_range(1, 100, True), True),
                "stateless": (_stateless, True)},
}


def _check_space(data: Any, source: str) -> None:
    if isinstance(data, dict) and data.get("format", SPACE_FORMAT) != SPACE_FORMAT:
        raise ConfigError(f"{source}: format: this evo reads search-space format {SPACE_FORMAT}, got {data['format']!r}")
    check_sections(data, SPACE_SCHEMA, source, allowed_extra=("format",))
    w = data["weights"]
    if not w["low"] < w["high"]:
        raise ConfigError(f"{source}: [weights] low must be below high, got {w['low']!r} and {w['high']!r}")
    e = data["exponents"]
    has_range = "low" in e or "high" in e
    if has_range == ("choices" in e):
        raise ConfigError(f"{source}: [exponents] give either low and high (a continuous gene) or choices")
    if has_range:
        if "low" not in e or "high" not in e:
            raise ConfigError(f"{source}: [exponents] missing key {'low' if 'low' not in e else 'high'!r}")
        if not e["low"] < e["high"]:
            raise ConfigError(f"{source}: [exponents] low must be below high, got {e['low']!r} and {e['high']!r}")
    c = data["components"]
    if c["search"]:
        for key in ("low", "high"):
            if key not in c:
                raise ConfigError(f"{source}: [components] missing key {key!r} (needed when search = true)")
        if not c["low"] < c["high"]:
            raise ConfigError(f"{source}: [components] low must be below high, got {c['low']!r} and {c['high']!r}")


# --- the space --------------------------------------------------------------------------

Range = tuple[float, float]


@dataclass(frozen=True)
class SearchSpace:
    """A declared space of estimator settings (see the module docstring).

    Attributes:
        weight_range: (low, high) of every term weight ``W_t``, searched on a log10 scale.
        weight_off: each term has an on/off gene (off decodes to weight 0).
        exponent_range: (low, high) of a continuous exponent gene, or None.
        exponent_choices: the values of a categorical exponent gene, or None.
        component_range: (low, high) of per-component weights (log10), or None to fix them at 1.
        alignment: "search" (a gene) or the fixed alignment.
        first_step: a fixed first step, or a (low, high) log-scale gene.
        halvings: a fixed count, or an integer (low, high) gene.
        passes: a fixed count, or an integer (low, high) gene.
        stateless: "search" (a gene) or the fixed value.
    """

    weight_range: Range = (1e-6, 1e3)
    weight_off: bool = True
    exponent_range: Range | None = EXPONENT_RANGE
    exponent_choices: tuple[float, ...] | None = None
    component_range: Range | None = (1e-2, 1e2)
    alignment: str = "search"
    first_step: float | Range = 2.0 * math.pi
    halvings: int | Range = 16
    passes: int | Range = 1
    stateless: bool | str = "search"
    genes: tuple[Gene, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _check_space(self.to_dict(), "<space>")
        object.__setattr__(self, "genes", tuple(self._build_genes()))

    # construction -----------------------------------------------------------------------

    def _build_genes(self) -> list[Gene]:
        genes: list[Gene] = []
        lo, hi = self.weight_range
        for t in TERMS:
            if self.weight_off:
                genes.append(Gene(f"{t}.on", "choice", choices=(False, True)))
            genes.append(Gene(f"{t}.weight", "log", lo, hi))
            if self.exponent_choices is not None:
                genes.append(Gene(f"{t}.exponent", "choice", choices=tuple(self.exponent_choices)))
            else:
                genes.append(Gene(f"{t}.exponent", "real", *self.exponent_range))
            if self.component_range is not None:
                for i in range(N_COMPONENTS[t]):
                    genes.append(Gene(f"{t}.components.{i}", "log", *self.component_range))
        if self.alignment == "search":
            genes.append(Gene("dynamic.alignment", "choice", choices=ALIGNMENTS))
        if isinstance(self.first_step, tuple):
            genes.append(Gene("climber.first_step", "log", *self.first_step))
        for name in ("halvings", "passes"):
            v = getattr(self, name)
            if isinstance(v, tuple):
                genes.append(Gene(f"climber.{name}", "int", float(v[0]), float(v[1])))
        if self.stateless == "search":
            genes.append(Gene("climber.stateless", "choice", choices=(False, True)))
        return genes

    @property
    def dim(self) -> int:
        return len(self.genes)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.genes)

    @property
    def categorical(self) -> np.ndarray:
        """Boolean mask of the choice genes."""
        return np.array([g.categorical for g in self.genes])

    # genome <-> config ------------------------------------------------------------------

    def _dormant_weight(self) -> float:
        lo, hi = self.weight_range
        return float(np.clip(math.sqrt(lo * hi), lo, hi))

    def check_genome(self, genome: Sequence[float]) -> np.ndarray:
        g = np.asarray(genome, dtype=float)
        if g.shape != (self.dim,):
            raise ConfigError(f"a genome of this space has {self.dim} genes, got shape {g.shape}")
        for gene, v in zip(self.genes, g):
            if not gene.contains(float(v)):
                raise ConfigError(f"gene {gene.name}: {v!r} is outside the space")
        return g

    def decode(self, genome: Sequence[float]) -> EstimatorConfig:
        """The config a genome stands for."""
        g = dict(zip(self.names, (float(v) for v in self.check_genome(genome))))
        chosen = {gene.name: gene.choices[int(g[gene.name])] for gene in self.genes if gene.categorical}
        terms = {}
        for t in TERMS:
            on = chosen.get(f"{t}.on", True)
            weight = g[f"{t}.weight"] if on else 0.0
            exponent = float(chosen[f"{t}.exponent"]) if f"{t}.exponent" in chosen else g[f"{t}.exponent"]
            if self.component_range is not None:
                comps = tuple(g[f"{t}.components.{i}"] for i in range(N_COMPONENTS[t]))
            else:
                comps = (1.0,) * N_COMPONENTS[t]
            terms[t] = TermConfig(weight=weight, exponent=exponent, components=comps)
        climber = ClimberConfig(
            first_step=g.get("climber.first_step", self.first_step if not isinstance(self.first_step, tuple) else 0.0),
            halvings=int(g["climber.halvings"]) if "climber.halvings" in g else int(self.halvings),
            passes=int(g["climber.passes"]) if "climber.passes" in g else int(self.passes),
            stateless=bool(chosen.get("climber.stateless", self.stateless)),
        )
        return EstimatorConfig(**terms, alignment=chosen.get("dynamic.alignment", self.alignment),
                               bounds=DEFAULT_LIMITS, climber=climber)

    def encode(self, config: EstimatorConfig) -> np.ndarray:
        """The genome of a config; :class:`ConfigError` naming the setting if the space cannot
        represent it exactly."""
        values: dict[str, float] = {}

        def put(name: str, v: Any) -> None:
            gene = self.genes[self.names.index(name)]
            if gene.categorical:
                # A bool must match a bool (True == 1.0 otherwise).
                matches = [i for i, c in enumerate(gene.choices)
                           if c == v and isinstance(c, bool) == isinstance(v, bool)]
                if not matches:
                    raise ConfigError(f"gene {name}: {v!r} is not one of {gene.choices}")
                values[name] = float(matches[0])
            else:
                if not gene.contains(float(v)):
                    raise ConfigError(f"gene {name}: {v!r} is outside the space's range "
                                      f"[{gene.low:g}, {gene.high:g}]")
                values[name] = float(v)

        def fixed(name: str, v: Any, want: Any) -> None:
            if v != want:
                raise ConfigError(f"{name} = {v!r} is fixed at {want!r} in this space")

        for t in TERMS:
            term = config.term(t)
            if term.weight == 0.0:
                if not self.weight_off:
                    raise ConfigError(f"gene {t}.weight: 0 (off) needs a space with [weights] off = true")
                put(f"{t}.on", False)
                values[f"{t}.weight"] = self._dormant_weight()
            else:
                if self.weight_off:
                    put(f"{t}.on", True)
                put(f"{t}.weight", term.weight)
            put(f"{t}.exponent", term.exponent)
            if self.component_range is not None:
                for i, c in enumerate(term.components):
                    put(f"{t}.components.{i}", c)
            else:
                fixed(f"{t}.components", term.components, (1.0,) * N_COMPONENTS[t])
        if self.alignment == "search":
            put("dynamic.alignment", config.alignment)
        else:
            fixed("dynamic.alignment", config.alignment, self.alignment)
        c = config.climber
        for name in ("first_step", "halvings", "passes"):
            want = getattr(self, name)
            if isinstance(want, tuple):
                put(f"climber.{name}", getattr(c, name))
            else:
                fixed(f"climber.{name}", getattr(c, name), want)
        if self.stateless == "search":
            put("climber.stateless", c.stateless)
        else:
            fixed("climber.stateless", c.stateless, self.stateless)
        fixed("climber.start_pose", c.start_pose, ClimberConfig().start_pose)
        fixed("domain bounds", config.bounds, DEFAULT_LIMITS)
        return np.array([values[n] for n in self.names], dtype=float)

    def key(self, genome: Sequence[float]) -> str:
        """What a genome means, as a string: equal for genomes that decode to the same config
        (a dormant weight gene does not count). Used for "distinct" in the hall of fame."""
        return repr(to_dict(self.decode(genome)))

    # unit coordinates -------------------------------------------------------------------

    def to_unit(self, genome: np.ndarray) -> np.ndarray:
        """Genome(s) (..., dim) to unit coordinates in [0, 1]."""
        g = np.asarray(genome, dtype=float)
        return np.stack([gene.to_unit(g[..., i]) for i, gene in enumerate(self.genes)], axis=-1)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Unit coordinates (..., dim) to genome(s): any point of [0, 1]^dim is a valid genome."""
        u = np.asarray(u, dtype=float)
        return np.stack([gene.from_unit(u[..., i]) for i, gene in enumerate(self.genes)], axis=-1)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` genomes uniform in unit coordinates (log-uniform weights)."""
        return self.from_unit(rng.random((n, self.dim)))

    # TOML -------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        exps: dict[str, Any] = ({"choices": [float(v) for v in self.exponent_choices]}
                                if self.exponent_choices is not None else
                                {"low": float(self.exponent_range[0]), "high": float(self.exponent_range[1])}
                                if self.exponent_range is not None else {})
        comps: dict[str, Any] = {"search": self.component_range is not None}
        if self.component_range is not None:
            comps.update(low=float(self.component_range[0]), high=float(self.component_range[1]))

        def num_or_range(v: Any, cast: type) -> Any:
            return [cast(v[0]), cast(v[1])] if isinstance(v, tuple) else cast(v)

        return {
            "format": SPACE_FORMAT,
            "weights": {"low": float(self.weight_range[0]), "high": float(self.weight_range[1]), "off": self.weight_off},
            "exponents": exps,
            "components": comps,
            "dynamic": {"alignment": self.alignment},
            "climber": {"first_step": num_or_range(self.first_step, float),
                        "halvings": num_or_range(self.halvings, int),
                        "passes": num_or_range(self.passes, int),
                        "stateless": self.stateless},
        }

    @staticmethod
    def from_dict(data: dict[str, Any], source: str = "<space>") -> "SearchSpace":
        _check_space(data, source)
        e, c, cl = data["exponents"], data["components"], data["climber"]

        def num_or_range(v: Any, cast: type) -> Any:
            return (cast(v[0]), cast(v[1])) if isinstance(v, list) else cast(v)

        return SearchSpace(
            weight_range=(float(data["weights"]["low"]), float(data["weights"]["high"])),
            weight_off=data["weights"]["off"],
            exponent_range=(float(e["low"]), float(e["high"])) if "low" in e else None,
            exponent_choices=tuple(float(v) for v in e["choices"]) if "choices" in e else None,
            component_range=(float(c["low"]), float(c["high"])) if c["search"] else None,
            alignment=data["dynamic"]["alignment"],
            first_step=num_or_range(cl["first_step"], float),
            halvings=num_or_range(cl["halvings"], int),
            passes=num_or_range(cl["passes"], int),
            stateless=cl["stateless"],
        )

    def dumps(self) -> str:
        return tomli_w.dumps(self.to_dict())


DEFAULT_SPACE = SearchSpace()


def load_space(path: Path | str) -> SearchSpace:
    """Read a search space TOML file; errors name the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such search-space file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    return SearchSpace.from_dict(data, str(path))


def save_space(space: SearchSpace, path: Path | str) -> None:
    """Write a search space as TOML, atomically."""
    atomic_write_text(Path(path), space.dumps())
