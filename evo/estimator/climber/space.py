"""The climber family's search space and codec: which settings of an
:class:`ClimberEstimatorConfig` are genes, and how a genome maps to and from a config (thesis:
"Finding optimal algorithm settings", "Combining the error functions"; SPEC §5–6;
docs/search.md "The space").

:class:`ClimberSpace` declares the space (term weights ``W_t``, exponents ``p_t``,
per-component weights ``w_tn``, the dynamic term's alignment and the climber's settings) and
builds the generic :class:`~evo.search.genes.GeneSpace` the strategies see
(:attr:`ClimberSpace.genes`). Genes per term:

- ``<term>.on`` (choice false/true; off decodes to weight 0, its weight gene then dormant:
  encoded as the geometric middle of the weight range), ``<term>.weight`` (log),
  ``<term>.exponent`` (real, or a choice), ``<term>.components.<n>`` (log);
- ``dynamic.alignment`` (choice), ``climber.first_step`` (log), ``climber.halvings`` and
  ``climber.passes`` (int), ``climber.stateless`` (choice), each only when searched;
- with ``gyro`` (a space for scenarios with MotionPlus rates, issue 13): the gyro term's genes
  like every other term's, and the configs start from the calibration pose and take the gyro
  bias from the first ``gyro_calibration`` seconds (fixed, not genes).

``decode(encode(config)) == config`` exactly for every representable config; a config the
space cannot represent (a weight outside the range, a climber setting that differs from a
fixed one) is refused by :meth:`ClimberSpace.encode` with a message naming the gene. A space is
plain data (:meth:`ClimberSpace.to_dict`, the TOML of ``--space FILE``), validated
declaratively in :data:`SPACE_SCHEMA`; every error names the file and the key.

Longer than most modules (about 320 lines) because the space declaration, its file schema
and the codec that must invert it exactly are one unit: splitting them would split one contract.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np
from evo.arm.geometry import CALIBRATION_POSE, DEFAULT_LIMITS
from evo.errors import ConfigError
from evo.schema import Interval, IsBool, ListOf, NumberOrRange, OneOf, check_sections, show
from evo.search.genes import Gene, GeneSpace
from evo.estimator.climber.config import (
    ALIGNMENTS, ALL_TERMS, EXPONENT_RANGE, GYRO_TERM, MAX_GYRO_CALIBRATION, MAX_WEIGHT, N_COMPONENTS, TERMS,
    ClimberConfig, ClimberEstimatorConfig, TermConfig, to_dict,
)
from evo.estimator.climber.handset import HANDSET

SPACE_FORMAT = 1


# --- declarative validation of a space file ---------------------------------------------

_POSITIVE = Interval(0.0, MAX_WEIGHT, lo_open=True)
_EXPONENT = Interval(*EXPONENT_RANGE)


#: Section -> key -> (checker, required). Cross-key rules (low < high) are in _check_space.
SPACE_SCHEMA: dict[str, dict[str, tuple[Any, bool]]] = {
    "weights": {"low": (_POSITIVE, True), "high": (_POSITIVE, True), "off": (IsBool, True)},
    "exponents": {"low": (_EXPONENT, False), "high": (_EXPONENT, False),
                  "choices": (ListOf(_EXPONENT, min_len=2, unique=True, what="values"), False)},
    "components": {"search": (IsBool, True), "low": (_POSITIVE, False), "high": (_POSITIVE, False)},
    "dynamic": {"alignment": (OneOf(("search", *ALIGNMENTS)), True)},
    "climber": {"first_step": (NumberOrRange(Interval(0.0, 100.0, lo_open=True)), True),
                "halvings": (NumberOrRange(Interval(0, 40, integer=True)), True),
                "passes": (NumberOrRange(Interval(1, 100, integer=True)), True),
                "stateless": (OneOf((False, True, "search")), True)},
    "gyro": {"search": (IsBool, True), "calibration": (Interval(0.0, MAX_GYRO_CALIBRATION), True)},
}
#: A space file without [gyro] means no gyro genes (every space from before gyros).
_NO_GYRO = {"search": False, "calibration": 0.0}
#: The hand-set gyro term the gyro space's seeds carry (measured on heldout+gyro, docs/model.md).
HANDSET_GYRO = TermConfig(weight=10.0, exponent=2.0, components=(1.0, 1.0, 1.0))


def _check_space(data: Any, source: str) -> None:
    if isinstance(data, dict) and data.get("format", SPACE_FORMAT) != SPACE_FORMAT:
        raise ConfigError(f"{source}: format: this evo reads search-space format {SPACE_FORMAT}, got {data['format']!r}")
    if isinstance(data, dict) and data.get("family", "climber") != "climber":
        raise ConfigError(f"{source}: family: a space of estimator family {data['family']!r}, "
                          f"but this is the climber's space reader")
    if isinstance(data, dict) and "gyro" not in data:
        data = {**data, "gyro": _NO_GYRO}
    check_sections(data, SPACE_SCHEMA, source, allowed_extra=("format", "family"))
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
class ClimberSpace:
    """The climber family's declared space and its codec (see the module docstring).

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
        gyro: the gyro term's genes are in the space (for streams with MotionPlus rates).
        gyro_calibration: with ``gyro``, the configs' bias window (s) at the stream's start.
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
    gyro: bool = False
    gyro_calibration: float = 1.0
    genes: GeneSpace = field(init=False, repr=False, compare=False)

    @property
    def terms(self) -> tuple[str, ...]:
        return ALL_TERMS if self.gyro else TERMS

    def __post_init__(self) -> None:
        _check_space(self.to_dict(), "<space>")
        genes = tuple(self._build_genes())
        # The stateless climber is another algorithm, not a variant (docs/search.md "Why the GA stalls").
        niche = tuple(g.name for g in genes if g.name == "climber.stateless")
        object.__setattr__(self, "genes", GeneSpace(genes, niche=niche))

    # construction -----------------------------------------------------------------------

    def _build_genes(self) -> list[Gene]:
        genes: list[Gene] = []
        lo, hi = self.weight_range
        for t in self.terms:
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

    # genome <-> config ------------------------------------------------------------------

    def _dormant_weight(self) -> float:
        lo, hi = self.weight_range
        return float(np.clip(math.sqrt(lo * hi), lo, hi))

    def decode(self, genome: Sequence[float]) -> ClimberEstimatorConfig:
        """The config a genome stands for."""
        g = dict(zip(self.genes.names, (float(v) for v in self.genes.check_genome(genome))))
        chosen = {gene.name: gene.choices[int(g[gene.name])] for gene in self.genes.genes if gene.categorical}
        terms = {}
        for t in self.terms:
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
            **({"start_pose": CALIBRATION_POSE} if self.gyro else {}),
        )
        gyro = {"gyro_calibration": self.gyro_calibration} if self.gyro else {}
        return ClimberEstimatorConfig(**terms, alignment=chosen.get("dynamic.alignment", self.alignment),
                               bounds=DEFAULT_LIMITS, climber=climber, **gyro)

    def encode(self, config: ClimberEstimatorConfig) -> np.ndarray:
        """The genome of a config; :class:`ConfigError` naming the setting if the space cannot
        represent it exactly."""
        values: dict[str, float] = {}

        def put(name: str, v: Any) -> None:
            gene = self.genes.gene(name)
            if gene.categorical:
                # A bool must match a bool (True == 1.0 otherwise).
                matches = [i for i, c in enumerate(gene.choices)
                           if c == v and isinstance(c, bool) == isinstance(v, bool)]
                if not matches:
                    raise ConfigError(f"gene {name}: {show(v)} is not one of {gene.choices}")
                values[name] = float(matches[0])
            else:
                if not gene.contains(float(v)):
                    raise ConfigError(f"gene {name}: {show(v)} is outside the space's range "
                                      f"[{gene.low:g}, {gene.high:g}]")
                values[name] = float(v)

        def fixed(name: str, v: Any, want: Any) -> None:
            if v != want:
                raise ConfigError(f"{name} = {show(v)} is fixed at {show(want)} in this space")

        for t in self.terms:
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
        fixed("climber.start_pose", c.start_pose, CALIBRATION_POSE if self.gyro else ClimberConfig().start_pose)
        if self.gyro:
            fixed("gyro.calibration", config.gyro_calibration, self.gyro_calibration)
        else:
            fixed("gyro", (config.gyro, config.gyro_calibration), (ClimberEstimatorConfig().gyro, 0.0))
        fixed("domain bounds", config.bounds, DEFAULT_LIMITS)
        return np.array([values[n] for n in self.genes.names], dtype=float)

    def key(self, genome: Sequence[float]) -> str:
        """What a genome means, as a string: equal for genomes that decode to the same config
        (a dormant weight gene does not count). Used for "distinct" in the hall of fame."""
        return repr(to_dict(self.decode(genome)))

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

        out = {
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
        if self.gyro:  # written only for a gyro space: older space files stay byte for byte
            out["gyro"] = {"search": True, "calibration": float(self.gyro_calibration)}
        return out

    @staticmethod
    def from_dict(data: dict[str, Any], source: str = "<space>") -> "ClimberSpace":
        _check_space(data, source)
        e, c, cl = data["exponents"], data["components"], data["climber"]
        gy = data.get("gyro", _NO_GYRO)

        def num_or_range(v: Any, cast: type) -> Any:
            return (cast(v[0]), cast(v[1])) if isinstance(v, list) else cast(v)

        return ClimberSpace(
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
            gyro=gy["search"], gyro_calibration=float(gy["calibration"]) if gy["search"] else 1.0,
        )

    def seeds(self) -> list[np.ndarray]:
        """The hand-set configs as genomes, with this space's fixed climber settings put in (so a
        space that fixes, say, fewer halvings still starts from the thesis's weights); configs
        the space cannot represent are left out. A gyro space has each of them twice: without
        the gyro term and with :data:`HANDSET_GYRO`, from the calibration pose."""
        out = []
        for config, _ in HANDSET.values():
            fixed = {k: getattr(self, k) for k in ("first_step", "halvings", "passes")
                     if not isinstance(getattr(self, k), tuple)}
            if self.stateless != "search":
                fixed["stateless"] = self.stateless
            variants = [replace(config, climber=replace(config.climber, **fixed))]
            if self.gyro:
                cal = replace(variants[0], climber=replace(variants[0].climber, start_pose=CALIBRATION_POSE),
                              gyro_calibration=self.gyro_calibration)
                variants = [cal, replace(cal, gyro=HANDSET_GYRO)]
            for v in variants:
                try:
                    out.append(self.encode(v))
                except ConfigError:
                    continue
        return out


DEFAULT_SPACE = ClimberSpace()
#: The default space for scenarios with gyros ("+gyro" sets).
GYRO_SPACE = ClimberSpace(gyro=True)
