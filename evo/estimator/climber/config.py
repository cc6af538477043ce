"""Estimator configuration: weights and exponents of the error terms and the climber's
settings (thesis: "Combining the error functions", "Error minimising approach"; SPEC §5).

    e(x) = sum over terms t of  W_t · e_t(x) ** p_t,   e_t(x) = sum_n w_tn · |...|_n

``W_t`` is a term's ``weight`` (0 switches it off), ``p_t`` its ``exponent`` and ``w_tn``
its per-component ``components`` (per sensor for static, dynamic and gyro, per angle for
domain, smooth0 and smooth1). The ``gyro`` term (issue 13; not in the thesis) compares each
candidate sensor frame with the previous estimate's turned by the MotionPlus rates over the
interval; its section is optional in files (absent: off), so every older config still loads
and is written back byte for byte. The weight multiplies after the exponent, so that the thesis's
"squared constraint with w = 0.05" is ``0.05 · e_t²`` (its note that the squared weight is
about the square of the linear one only holds that way).

Validation is declared once, in :data:`SCHEMA`; every error names the file and the key.
Files are read and written by :mod:`evo.estimator.registry` (any family) through
:mod:`evo.tomlfile`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

from evo.arm.geometry import DEFAULT_LIMITS, JointLimits
from evo.tomlfile import dumps_toml
from evo.errors import ConfigError
from evo.schema import IsBool, Interval, ListOf, OneOf, check_sections, number_in

TERMS: tuple[str, ...] = ("static", "domain", "smooth0", "smooth1", "dynamic")
#: The gyro term comes after the thesis's five (its index in the kernel's arrays is 5).
GYRO_TERM = "gyro"
ALL_TERMS: tuple[str, ...] = (*TERMS, GYRO_TERM)
#: Number of components of each term: sensors (3) or angles (7).
N_COMPONENTS: dict[str, int] = {"static": 3, "domain": 7, "smooth0": 7, "smooth1": 7, "dynamic": 3, "gyro": 3}
#: Longest gyro-bias calibration window (s).
MAX_GYRO_CALIBRATION = 60.0
ALIGNMENTS: tuple[str, ...] = ("current", "centred")
FORMAT = 1

MAX_WEIGHT = 1e8
EXPONENT_RANGE = (0.25, 4.0)


@dataclass(frozen=True)
class TermConfig:
    """One error term: ``weight · (sum_n components[n] · |...|_n) ** exponent``."""

    weight: float
    exponent: float
    components: tuple[float, ...]

    @property
    def active(self) -> bool:
        return self.weight > 0.0 and any(c > 0.0 for c in self.components)


@dataclass(frozen=True)
class ClimberConfig:
    """Coordinate hill climbing (thesis: "Error minimising approach").

    Attributes:
        first_step: the first step size (2π jumps between periodic copies of a minimum).
        halvings: how many times the step is halved (16 gives 17 step sizes).
        passes: at most this many passes over the seven angles per step size; a level
            ends early after a pass that improved nothing.
        start_pose: the pose of the first frame (and of every frame when stateless).
        stateless: start every frame from ``start_pose`` and ignore history (H3).
    """

    first_step: float = 2.0 * math.pi
    halvings: int = 16
    passes: int = 1
    start_pose: tuple[float, ...] = (0.0,) * 7
    stateless: bool = False


def _term(weight: float, exponent: float, n: int, component: float = 1.0) -> TermConfig:
    return TermConfig(weight=weight, exponent=exponent, components=(component,) * n)


@dataclass(frozen=True)
class ClimberEstimatorConfig:
    """The whole estimator setting. Defaults: the thesis's initial hand-set configuration,
    ``e_s0 + e_s1 + e_dyn²`` with smoothness 0.01 and domain 1."""

    static: TermConfig = field(default_factory=lambda: _term(0.0, 2.0, 3))
    domain: TermConfig = field(default_factory=lambda: _term(1.0, 1.0, 7))
    smooth0: TermConfig = field(default_factory=lambda: _term(0.01, 1.0, 7))
    smooth1: TermConfig = field(default_factory=lambda: _term(0.01, 1.0, 7))
    dynamic: TermConfig = field(default_factory=lambda: _term(1.0, 2.0, 3))
    alignment: Literal["current", "centred"] = "current"
    bounds: JointLimits = field(default_factory=lambda: DEFAULT_LIMITS)
    climber: ClimberConfig = field(default_factory=ClimberConfig)
    provenance: tuple[tuple[str, str], ...] = ()
    #: The gyro term (off by default) and the seconds at the stream's start whose mean gyro
    #: rate is taken as each axis's bias (the arm held in the calibration pose; 0: none).
    gyro: TermConfig = field(default_factory=lambda: _term(0.0, 1.0, 3))
    gyro_calibration: float = 0.0

    @property
    def uses_gyro(self) -> bool:
        return self.gyro.active

    def __post_init__(self) -> None:
        validate(to_dict(self), "<config>")

    def term(self, name: str) -> TermConfig:
        return getattr(self, name)

    def with_term(self, name: str, **changes: Any) -> "ClimberEstimatorConfig":
        return replace(self, **{name: replace(self.term(name), **changes)})

    def without_provenance(self) -> "ClimberEstimatorConfig":
        return replace(self, provenance=())


# --- declarative validation -------------------------------------------------------------

_weight = number_in(0.0, MAX_WEIGHT)
_angle = number_in(-100.0, 100.0)


def _term_schema(name: str) -> dict[str, Any]:
    return {
        "weight": _weight,
        "exponent": number_in(*EXPONENT_RANGE),
        "components": ListOf(_weight, N_COMPONENTS[name]),
    }


#: Section -> key -> checker. Every key is required; no other key is allowed.
SCHEMA: dict[str, dict[str, Any]] = {
    "static": _term_schema("static"),
    "domain": {**_term_schema("domain"), "lower": ListOf(_angle, 7), "upper": ListOf(_angle, 7)},
    "smooth0": _term_schema("smooth0"),
    "smooth1": _term_schema("smooth1"),
    "dynamic": {**_term_schema("dynamic"), "alignment": OneOf(ALIGNMENTS)},
    "gyro": {**_term_schema("gyro"), "calibration": number_in(0.0, MAX_GYRO_CALIBRATION)},
    "climber": {
        "first_step": number_in(0.0, 100.0, lo_open=True),
        "halvings": Interval(0, 40, integer=True),
        "passes": Interval(1, 100, integer=True),
        "start_pose": ListOf(_angle, 7),
        "stateless": IsBool,
    },
}
#: Sections that may be left out, and top-level keys beside the sections.
OPTIONAL_SECTIONS = ("provenance", GYRO_TERM)
TOP_KEYS = ("format", "family")


def validate(data: dict[str, Any], source: str) -> None:
    """Raise :class:`ConfigError` naming ``source`` and the key for anything off-schema."""
    if isinstance(data, dict) and data.get("family", "climber") != "climber":
        raise ConfigError(f"{source}: family: a config of estimator family {data['family']!r}, "
                          f"not of the climber")
    if isinstance(data, dict) and "format" in data and data["format"] != FORMAT:
        raise ConfigError(f"{source}: format: this evo reads format {FORMAT}, got {data['format']!r}")
    if isinstance(data, dict) and GYRO_TERM not in data:
        data = {**data, GYRO_TERM: _GYRO_OFF}
    check_sections(data, SCHEMA, source, allowed_extra=(*OPTIONAL_SECTIONS, *TOP_KEYS))
    lower, upper = data["domain"]["lower"], data["domain"]["upper"]
    for i, (lo, hi) in enumerate(zip(lower, upper)):
        if not lo < hi:
            raise ConfigError(f"{source}: [domain] lower[{i}] must be below upper[{i}], got {lo} and {hi}")
    prov = data.get("provenance", {})
    if not isinstance(prov, dict) or not all(isinstance(v, (str, int, float, bool)) for v in prov.values()):
        raise ConfigError(f"{source}: [provenance] holds plain strings and numbers only")


#: The [gyro] section a file without one means.
_GYRO_OFF = {"weight": 0.0, "exponent": 1.0, "components": [1.0, 1.0, 1.0], "calibration": 0.0}


# --- conversion -------------------------------------------------------------------------

def to_dict(config: ClimberEstimatorConfig) -> dict[str, Any]:
    """Plain data (TOML-ready) of a config."""
    out: dict[str, Any] = {"format": FORMAT}
    for name in TERMS:
        t = config.term(name)
        out[name] = {"weight": float(t.weight), "exponent": float(t.exponent),
                     "components": [float(c) for c in t.components]}
    out["domain"]["lower"] = [float(v) for v in config.bounds.lower]
    out["domain"]["upper"] = [float(v) for v in config.bounds.upper]
    out["dynamic"]["alignment"] = config.alignment
    g = config.gyro
    gyro = {"weight": float(g.weight), "exponent": float(g.exponent),
            "components": [float(v) for v in g.components], "calibration": float(config.gyro_calibration)}
    if gyro != _GYRO_OFF:  # written only when it says something: older files stay byte for byte
        out[GYRO_TERM] = gyro
    c = config.climber
    out["climber"] = {"first_step": float(c.first_step), "halvings": c.halvings, "passes": c.passes,
                      "start_pose": [float(v) for v in c.start_pose], "stateless": c.stateless}
    if config.provenance:
        out["provenance"] = dict(config.provenance)
    return out


def from_dict(data: dict[str, Any], source: str = "<config>") -> ClimberEstimatorConfig:
    """A validated config from plain data; errors name ``source`` and the key."""
    validate(data, source)
    terms = {
        name: TermConfig(weight=float(data[name]["weight"]), exponent=float(data[name]["exponent"]),
                         components=tuple(float(v) for v in data[name]["components"]))
        for name in TERMS
    }
    cl = data["climber"]
    g = data.get(GYRO_TERM, _GYRO_OFF)
    return ClimberEstimatorConfig(
        **terms,
        alignment=data["dynamic"]["alignment"],
        bounds=JointLimits(lower=tuple(float(v) for v in data["domain"]["lower"]),
                           upper=tuple(float(v) for v in data["domain"]["upper"])),
        climber=ClimberConfig(first_step=float(cl["first_step"]), halvings=cl["halvings"],
                              passes=cl["passes"], start_pose=tuple(float(v) for v in cl["start_pose"]),
                              stateless=cl["stateless"]),
        provenance=tuple((str(k), str(v)) for k, v in data.get("provenance", {}).items()),
        gyro=TermConfig(weight=float(g["weight"]), exponent=float(g["exponent"]),
                        components=tuple(float(v) for v in g["components"])),
        gyro_calibration=float(g["calibration"]),
    )


def dumps_config(config: ClimberEstimatorConfig, header: str = "") -> str:
    return dumps_toml(to_dict(config), header)
