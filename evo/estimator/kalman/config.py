"""Settings of the ``kalman`` estimator family: the statistical deviations the thesis's
"Future work" says "need to be known", and the filter's structural choices (issue 11).

TOML form (a top-level ``family = "kalman"`` names the family; ``[provenance]`` optional)::

    family = "kalman"

    [kalman]
    process = [..7 jerk (or acceleration) deviations, one per joint..]
    measurement = [..3 reading deviations in m/s², one per sensor..]
    init_angle = 0.3      # start deviations
    init_rate = 1.0
    init_accel = 10.0
    state = "accelerations"   # or "rates"
    iterations = 3            # 1: extended filter; more: iterated
    saturation = "onesided"   # or "drop", "keep"
    start = "static"          # or "middle"
    clamp = true
    candidates = false        # also try the climber's static solution as a start
    candidate_prior = 1.0     # weight of the prior in choosing between the starts
    bias = false              # nine reading-bias states (zero offsets)
    bias_init = 0.4
    bias_walk = 0.01
    gyro = false              # the MotionPlus rates as 9 more measurements (issue 13)
    gyro_measurement = [..3 gyro-rate deviations in rad/s, one per sensor..]
    gyro_bias = false         # nine gyro-bias states
    gyro_bias_init = 0.003    # rad/s (what the calibration leaves)
    gyro_bias_walk = 0.001    # rad/s per √s
    calibration = 1.0         # seconds of the calibration pose (start = "calibration")
    calibration_angle = 0.05  # the start's angle deviation after the calibration pose
    hypotheses = 1            # a bank of filters on the static twins (1: one filter)
    spawn_every = 10          # frames between the bank's twin searches
    spawn_starts = 8          # random starts of each search
    spawn_distance = 0.05     # m: a twin this far from every filter gets one of its own
    forget = 0.9              # per-frame discount of a filter's prediction misfit
    pull = [..7 pulls to the middle of the limits, one per joint, rad⁻²·s⁻¹; 0: none..]
    fit_offsets = false       # fit each unit's zero offsets while running
    fit_axes = false          # fit where the upper-arm and forearm units see the elbow's axis
    offset_prior = 0.7        # s of readings the offsets' prior (none) weighs as
    axis_prior = 0.9          # s of readings the axes' prior (nominal) weighs as
    axis_dynamics = 2.0       # m/s²: frames with this much dynamic part count half in the axes' fit
    offset_dynamics = 0.0     # m/s²: the same in each unit's offsets' fit (0: every frame counts whole)
    hand_readout = 0.0        # rad: the filter's belief about the hand's turn about the vertical
                              # in the read-out by the limits' prior (0: off, read out as filtered)

Every key from ``gyro`` on is optional, and its default is the filter without gyros (or
without a bank, a pull, fits or the hand's read-out), so every kalman config file written
before them loads and means what it meant. Every deviation must be a positive number, every
pull a number ≥ 0; errors name the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal

from evo.errors import ConfigError
from evo.schema import Interval, IsBool, ListOf, OneOf, check_sections
from evo.tomlfile import dumps_toml, read_toml, write_toml

FAMILY = "kalman"
STATES: tuple[str, ...] = ("accelerations", "rates")
SATURATIONS: tuple[str, ...] = ("onesided", "drop", "keep")
STARTS: tuple[str, ...] = ("static", "middle", "calibration")
MAX_DEVIATION = 1e6

_deviation = Interval(0.0, MAX_DEVIATION, lo_open=True)


SCHEMA: dict[str, dict[str, Any]] = {
    "kalman": {
        "process": ListOf(_deviation, 7),
        "measurement": ListOf(_deviation, 3),
        "init_angle": _deviation,
        "init_rate": _deviation,
        "init_accel": _deviation,
        "state": OneOf(STATES),
        "iterations": Interval(1, 10, integer=True),
        "saturation": OneOf(SATURATIONS),
        "start": OneOf(STARTS),
        "clamp": IsBool,
        "candidates": (IsBool, False),
        "candidate_prior": (Interval(0.0, 1.0), False),
        "bias": (IsBool, False),
        "bias_init": (_deviation, False),
        "bias_walk": (_deviation, False),
        "gyro": (IsBool, False),
        "gyro_measurement": (ListOf(_deviation, 3), False),
        "gyro_bias": (IsBool, False),
        "gyro_bias_init": (_deviation, False),
        "gyro_bias_walk": (_deviation, False),
        "calibration": (Interval(0.0, 60.0, lo_open=True), False),
        "calibration_angle": (_deviation, False),
        "hypotheses": (Interval(1, 16, integer=True), False),
        "spawn_every": (Interval(1, 10_000, integer=True), False),
        "spawn_starts": (Interval(1, 1000, integer=True), False),
        "spawn_distance": (Interval(0.0, 10.0, lo_open=True), False),
        "forget": (Interval(0.0, 1.0, lo_open=True), False),
        "pull": (ListOf(Interval(0.0, MAX_DEVIATION), 7), False),
        "fit_offsets": (IsBool, False),
        "fit_axes": (IsBool, False),
        "offset_prior": (_deviation, False),
        "axis_prior": (_deviation, False),
        "axis_dynamics": (_deviation, False),
        "offset_dynamics": (Interval(0.0, MAX_DEVIATION), False),
        "hand_readout": (Interval(0.0, 100.0), False),
    },
}


@dataclass(frozen=True)
class KalmanConfig:
    """The filter's settings (default deviations: ``runs/kalman/first/medium.toml``, tuned on
    train/medium, to three digits; see docs/model.md "Kalman family").

    Attributes:
        process: per joint a1..a7, the deviation of the white noise driving the state's
            highest derivative (jerk in rad/s³·√s with accelerations in the state,
            angular acceleration in rad/s²·√s without).
        measurement: per sensor (upper, fore, hand), the deviation of a reading, m/s²
            (quantisation, idle noise and everything the model does not know).
        init_angle, init_rate, init_accel: deviations of the start state.
        state: "accelerations" (angles, rates, accelerations) or "rates" (angles, rates).
        iterations: Gauss–Newton iterations of the update (1 is the extended filter).
        saturation: what a reading at 0 or 255 counts does (see evo.estimator.kalman.filter).
        start: "static" (the climber's static solution of the first frame), "middle"
            (the middle of the joint limits) or "calibration" (the stream starts with
            ``calibration`` seconds of the arm at rest in
            :data:`evo.arm.geometry.CALIBRATION_POSE`: those frames give that pose, their
            gyro rates' mean is each axis's zero offset, subtracted from every later rate,
            and the filter starts from the pose at the first frame after them; see
            docs/model.md "Kalman with gyros").
        clamp: keep the angles inside the joint limits.
        candidates: also start each frame's update from the climber's static solution (a
            stream of its own) and keep whichever start ends at the lower cost.
        candidate_prior: the weight of the prior's part in that cost (1: the MAP cost; 0: the
            readings' misfit alone, which lets a diverged, over-confident filter recover).
        bias: nine more states, one reading bias per sensor axis (a unit's zero offset).
        bias_init: the biases' start deviation (m/s²; ±2 counts uniform is about 0.35).
        bias_walk: the biases' random-walk deviation (m/s² per √s).
        gyro: use the gyro rates as measurements (a stream without gyros is refused).
        gyro_measurement: per sensor, the deviation of a gyro rate, rad/s.
        gyro_bias: nine more states, one gyro bias per sensor axis (what the calibration
            left, plus the drift).
        gyro_bias_init, gyro_bias_walk: their start deviation (rad/s) and random walk
            (rad/s per √s).
        calibration: seconds of calibration pose at the stream's start (start = "calibration").
        calibration_angle: the angles' start deviation after the calibration pose (rad).
        hypotheses: how many filters the bank of :mod:`evo.estimator.kalman.bank` keeps
            (1: a single filter, no bank).
        spawn_every: frames between the bank's searches for static twins of the leader's pose.
        spawn_starts: random starts of each search.
        spawn_distance: a twin farther than this (heading-aligned end-point MAE, m) from
            every filter of the bank starts a filter of its own.
        forget: the per-frame discount of each filter's prediction misfit, by which the bank
            ranks them (0.9: about the last ten frames count).
        pull: per joint, the information per second (rad⁻²·s⁻¹) of a pseudo-measurement
            "this angle is the middle of its limits", made after every update (0: none). It
            is the prior of where an angle the readings leave free lies, most of all the
            hand's turn about the vertical (docs/model.md "The pull to the middle of the limits").
        fit_offsets: fit each unit's zero offsets while running: a sphere fit of the readings
            less the leading filter's dynamic part (:mod:`evo.estimator.kalman.selfcal`;
            docs/model.md "Fitting the units while running").
        fit_axes: fit where the upper-arm and forearm units see the elbow's axis (a mount
            tilted about x or y moves it) and turn their readings so.
        offset_prior: the offsets' prior (none) weighs as much as this many seconds of
            readings from every direction.
        axis_prior: the axes' prior (nominal mounts) weighs as much as this many seconds.
        axis_dynamics: a frame counts 1 / (1 + |d|²/axis_dynamics²) in the axes' fit, d the
            dynamic part of the upper-arm and forearm readings (m/s²): motion breaks the hinge
            constraint.
        offset_dynamics: likewise, a unit's frame counts 1 / (1 + |d|²/offset_dynamics²) in
            its offsets' fit, d its dynamic part (m/s²), the part the leader gets most wrong;
            0: every frame counts by its interval alone.
        hand_readout: read the wrist's angles out by the least expected error along the hand's
            turn about the vertical, the direction the readings leave free, under the prior
            of angles uniform within the limits times a Gaussian of this deviation (rad)
            about the filter's turn; the filter's state is not changed (0: off;
            :mod:`evo.estimator.kalman.readout`, docs/model.md "Reading out the hand's turn").
    """

    process: tuple[float, ...] = (338.0, 32.4, 31.1, 44.7, 23.5, 13.7, 13.8)
    measurement: tuple[float, ...] = (1.34, 0.827, 2.96)
    init_angle: float = 0.301
    init_rate: float = 1.0
    init_accel: float = 10.0
    state: Literal["accelerations", "rates"] = "accelerations"
    iterations: int = 3
    saturation: Literal["onesided", "drop", "keep"] = "onesided"
    start: Literal["static", "middle"] = "static"
    clamp: bool = True
    candidates: bool = False
    candidate_prior: float = 1.0
    bias: bool = False
    bias_init: float = 0.4
    bias_walk: float = 0.01
    gyro: bool = False
    gyro_measurement: tuple[float, ...] = (0.05, 0.05, 0.05)
    gyro_bias: bool = False
    gyro_bias_init: float = 0.003
    gyro_bias_walk: float = 0.001
    calibration: float = 1.0
    calibration_angle: float = 0.05
    hypotheses: int = 1
    spawn_every: int = 10
    spawn_starts: int = 8
    spawn_distance: float = 0.05
    forget: float = 0.9
    pull: tuple[float, ...] = (0.0,) * 7
    fit_offsets: bool = False
    fit_axes: bool = False
    offset_prior: float = 0.7
    axis_prior: float = 0.9
    axis_dynamics: float = 2.0
    offset_dynamics: float = 0.0
    hand_readout: float = 0.0
    provenance: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "process", tuple(float(v) for v in self.process))
        object.__setattr__(self, "measurement", tuple(float(v) for v in self.measurement))
        object.__setattr__(self, "gyro_measurement", tuple(float(v) for v in self.gyro_measurement))
        object.__setattr__(self, "pull", tuple(float(v) for v in self.pull))
        for f in fields(self):  # a float field given as an integer (TOML "0") is the float: one
            v = getattr(self, f.name)  # compiled signature, not a second one (a 10-s compile)
            if f.type == "float" and isinstance(v, int) and not isinstance(v, bool):
                object.__setattr__(self, f.name, float(v))
        check_sections({"kalman": _body(self)}, SCHEMA, "<kalman config>")

    @property
    def needs_gyro(self) -> bool:
        """Whether the filter needs a stream with gyro rates."""
        return self.gyro

    @property
    def family(self) -> str:
        return FAMILY

    def to_dict(self) -> dict[str, Any]:
        """Plain data (TOML-ready), with the family key."""
        out: dict[str, Any] = {"family": FAMILY, "kalman": _body(self)}
        if self.provenance:
            out["provenance"] = dict(self.provenance)
        return out

    @staticmethod
    def from_dict(data: Any, source: str = "<config>") -> "KalmanConfig":
        """A validated config from plain data; errors name ``source`` and the key."""
        if isinstance(data, dict) and "family" not in data and "kalman" not in data:
            raise ConfigError(f"{source}: family: not a {FAMILY} config (no family = \"{FAMILY}\" key and no "
                              f"[{FAMILY}] table; a climber config?)")
        if isinstance(data, dict) and data.get("family", FAMILY) != FAMILY:
            raise ConfigError(f"{source}: family: this is the {FAMILY!r} family's reader, got {data['family']!r}")
        check_sections(data, SCHEMA, source, allowed_extra=("family", "provenance"))
        prov = data.get("provenance", {})
        if not isinstance(prov, dict) or not all(isinstance(v, (str, int, float, bool)) for v in prov.values()):
            raise ConfigError(f"{source}: [provenance] holds plain strings and numbers only")
        k = data["kalman"]
        return KalmanConfig(**{f.name: k[f.name] for f in fields(KalmanConfig) if f.name in k},
                            provenance=tuple((str(a), str(b)) for a, b in prov.items()))

    def without_provenance(self) -> "KalmanConfig":
        from dataclasses import replace
        return replace(self, provenance=())

    def with_genes(self, genes: dict[str, float]) -> "KalmanConfig":
        """This config with the named deviations of :data:`KALMAN_GENES` replaced."""
        process, measurement, gyro = list(self.process), list(self.measurement), list(self.gyro_measurement)
        pull = list(self.pull)
        scalars: dict[str, float] = {}
        for name, value in genes.items():
            if name.startswith("pull_a"):
                pull[int(name[len("pull_a"):]) - 1] = value
            elif name.startswith("process_"):
                process[int(name[len("process_a"):]) - 1] = value
            elif name.startswith("measurement_"):
                measurement[SENSORS.index(name[len("measurement_"):])] = value
            elif name.startswith("gyro_") and name[len("gyro_"):] in SENSORS:
                gyro[SENSORS.index(name[len("gyro_"):])] = value
            elif name in ("init_angle", "init_rate", "init_accel", "bias_init", "bias_walk", "gyro_bias_init",
                          "gyro_bias_walk", "calibration_angle", *FIT_GENE_NAMES, *READOUT_GENE_NAMES):
                scalars[name] = value
            else:
                raise ConfigError(f"unknown kalman gene {name!r}")
        from dataclasses import replace
        return replace(self, process=tuple(process), measurement=tuple(measurement),
                       gyro_measurement=tuple(gyro), pull=tuple(pull), **scalars)


def _body(c: KalmanConfig) -> dict[str, Any]:
    return {"process": list(c.process), "measurement": list(c.measurement), "init_angle": c.init_angle,
            "init_rate": c.init_rate, "init_accel": c.init_accel, "state": c.state,
            "iterations": c.iterations, "saturation": c.saturation, "start": c.start, "clamp": c.clamp,
            "candidates": c.candidates, "candidate_prior": c.candidate_prior, "bias": c.bias, "bias_init": c.bias_init,
            "bias_walk": c.bias_walk, **_optional_body(c, GYRO_KEYS), **_optional_body(c, BANK_KEYS),
            **_optional_body(c, PULL_KEYS), **_optional_body(c, FIT_KEYS), **_optional_body(c, READOUT_KEYS)}


#: The keys added for gyros (issue 13) and their defaults.
GYRO_KEYS: tuple[str, ...] = ("gyro", "gyro_measurement", "gyro_bias", "gyro_bias_init", "gyro_bias_walk",
                              "calibration", "calibration_angle")


#: The keys of the hypothesis bank (issue 11) and their defaults.
BANK_KEYS: tuple[str, ...] = ("hypotheses", "spawn_every", "spawn_starts", "spawn_distance", "forget")
#: The pull to the middle of the limits (issue 11), written only when some joint has one.
PULL_KEYS: tuple[str, ...] = ("pull",)
#: The units' fits while running (issue 11), written only when one differs from its default.
FIT_KEYS: tuple[str, ...] = ("fit_offsets", "fit_axes", "offset_prior", "axis_prior", "axis_dynamics",
                             "offset_dynamics")
#: The hand's read-out (issue 11), written only when it is on.
READOUT_KEYS: tuple[str, ...] = ("hand_readout",)


def _optional_body(c: KalmanConfig, keys: tuple[str, ...]) -> dict[str, Any]:
    """A group of optional keys, written only when one differs from its default: a config
    without gyros (or without a bank) writes the very file it wrote before them."""
    default = KalmanConfig.__dataclass_fields__
    if all(getattr(c, k) == default[k].default for k in keys):
        return {}
    return {k: list(v) if isinstance(v := getattr(c, k), tuple) else v for k in keys}


SENSORS: tuple[str, ...] = ("upper", "fore", "hand")

#: The search's genes: (parameter name, low, high), all searched on a log scale.
KALMAN_GENES: tuple[tuple[str, float, float], ...] = (
    *((f"process_a{j}", 1.0, 3000.0) for j in range(1, 8)),
    *((f"measurement_{s}", 0.05, 20.0) for s in SENSORS),
    ("init_angle", 0.01, 3.0),
)

#: The gyro genes (issue 13), in a space only when asked for (:class:`KalmanSpace` ``gyro``).
KALMAN_GYRO_GENES: tuple[tuple[str, float, float], ...] = (
    *((f"gyro_{s}", 0.002, 2.0) for s in SENSORS),
    ("calibration_angle", 0.005, 1.0),
)
#: The gyro-bias genes (issue 24 item 2), in a space only when asked for (:class:`KalmanSpace`
#: ``gyro_bias``): the bias states' start deviation (rad/s) and random walk (rad/s per √s).
KALMAN_GYRO_BIAS_GENES: tuple[tuple[str, float, float], ...] = (
    ("gyro_bias_init", 1e-4, 0.1), ("gyro_bias_walk", 1e-5, 0.01))
#: The pull genes (issue 11), in a space only when asked for (:class:`KalmanSpace` ``pull``):
#: the wrist's three joints, whose turn about the vertical the readings leave free.
KALMAN_PULL_GENES: tuple[tuple[str, float, float], ...] = tuple((f"pull_a{j}", 0.01, 100.0) for j in (5, 6, 7))
#: The fit genes (issue 11), in a space only when asked for (:class:`KalmanSpace` ``fit``).
KALMAN_FIT_GENES: tuple[tuple[str, float, float], ...] = (
    ("offset_prior", 0.05, 20.0), ("axis_prior", 0.05, 20.0), ("axis_dynamics", 0.1, 20.0))
FIT_GENE_NAMES: tuple[str, ...] = tuple(n for n, _, _ in KALMAN_FIT_GENES)
#: The read-out gene (issue 11), in a space only when asked for (:class:`KalmanSpace` ``readout``).
KALMAN_READOUT_GENES: tuple[tuple[str, float, float], ...] = (("hand_readout", 0.05, 5.0),)
READOUT_GENE_NAMES: tuple[str, ...] = tuple(n for n, _, _ in KALMAN_READOUT_GENES)
#: The gyro form's genes: the deviations but ``init_angle`` (the calibration start has
#: ``calibration_angle`` instead), then the gyro genes.
KALMAN_GENES_WITH_GYRO: tuple[tuple[str, float, float], ...] = (
    *(g for g in KALMAN_GENES if g[0] != "init_angle"), *KALMAN_GYRO_GENES)


def gyro_config(base: KalmanConfig | None = None) -> KalmanConfig:
    """The default filter with gyros: ``base`` (default :class:`KalmanConfig`) with the gyro
    measurement and the calibration start, without gyro-bias states (the calibration takes
    the zero offsets; the bias states cost 30 % of the speed and measured no better) and
    without clamping into the joint limits (the mocap clips' arms leave the model's limits;
    with gyros the filter follows them: 0.027 m against 0.112 m clamped, the same on the
    simulated sets). Measurements: docs/model.md "Kalman with gyros"."""
    from dataclasses import replace
    return replace(base or KalmanConfig(), gyro=True, gyro_bias=False, start="calibration", clamp=False)


def load_kalman_config(path: Path | str) -> KalmanConfig:
    """Read a kalman TOML config file (through the one TOML reader); a config of another
    family is refused naming the file."""
    return KalmanConfig.from_dict(read_toml(path, "config file"), str(path))


def dumps_kalman_config(config: KalmanConfig, header: str = "") -> str:
    return dumps_toml(config.to_dict(), header)


def save_kalman_config(config: KalmanConfig, path: Path | str, header: str = "") -> None:
    """Write a kalman config as TOML, atomically."""
    write_toml(path, config.to_dict(), header)
