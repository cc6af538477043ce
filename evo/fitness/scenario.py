"""Scenario specs and the seeded simulator (thesis: "Sample generation", "Reproducing
WiiMote readings"; SPEC §3–4).

A :class:`ScenarioSpec` is frozen and hashable: it names everything a scenario depends on,
so :func:`simulate` is a pure function of it and gives bit-identical arrays in any process.
Randomness comes from ``numpy.random.SeedSequence(seed)`` split into independent streams
(motion, timing, sensor units, per-sample noise, mounts), so switching one noise source
on does not change the motion.

Other scenario sources (motion-capture clips, :mod:`evo.mocap.scenario`) sense their own
motions with the same model through this module's public functions: :func:`streams` (the
seeded generators), :func:`misplace` (mount errors), :func:`frame_times` and :func:`sense`
(readings, counts and noise of a motion with known angles and derivatives).

Gyros (issue 13): a spec with ``gyro`` set also senses each unit's angular velocity through
the MotionPlus model (:mod:`evo.arm.gyro`) from a sixth, separate stream, so a spec with and
without gyros gives the same motion, readings and counts. ``calibration`` seconds at the
start hold :data:`~evo.arm.geometry.CALIBRATION_POSE` (the documented start-of-stream
reference: arm hanging at rest, the remote pointing forward), then the motion starts from it.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace

import numpy as np

from evo.arm.geometry import CALIBRATION_POSE, ArmGeometry
from evo.arm.gyro import counts_from_rate, rate_from_counts
from evo.arm.kinematics import sensor_angular_velocity, sensor_readings_first
from evo.arm.sensor import COUNTS_PER_G, G, ZERO_COUNT, counts_float, dequantise
from evo.errors import EvoError, ScenarioError
from evo.schema import Interval, ListOf, OneOf, check_fields
from evo.fitness.frames import Frames
from evo.fitness.motion import evaluate_plan, plan_movements, with_calibration
from evo.fitness.source import cached

#: Movement-time ranges (seconds) of the motion-speed regimes (SPEC §4).
REGIMES: dict[str, tuple[float, float]] = {
    "fast": (0.25, 0.5),
    "medium": (0.5, 1.0),
    "slow": (1.0, 2.0),
    "all": (0.25, 2.0),
}


def regime_range(regime: str) -> tuple[float, float]:
    try:
        return REGIMES[regime]
    except KeyError:
        raise ScenarioError(f"unknown regime {regime!r}; known: {', '.join(REGIMES)}") from None


#: Declared ranges of a scenario's noise (counts, metres, radians): beyond them a reading is
#: meaningless (a WiiMote axis spans 256 counts; a tilt past π is a tilt the other way).
NOISE_CONSTRAINTS = {
    "zero_offset": Interval(0.0, 256.0), "idle_noise": Interval(0.0, 256.0),
    "mount_shift": Interval(0.0, 1.0), "mount_tilt": Interval(0.0, math.pi),
}
SPEC_CONSTRAINTS = {
    "seed": Interval(0, 2**63 - 1, integer=True), "movement_time": Interval(0.05, 30.0),
    "duration": Interval(0.0, 86_400.0, lo_open=True), "dt": Interval(1e-4, 1.0),
    "jitter": Interval(0.0, 0.5, hi_open=True), "calibration": Interval(0.0, 60.0),
}
#: Declared ranges of the gyro's noise (deg/s, deg/s per √s): the fast range ends near 2259 deg/s.
GYRO_CONSTRAINTS = {
    "zero_offset": Interval(0.0, 2000.0), "noise": Interval(0.0, 2000.0), "drift": Interval(0.0, 100.0),
}
#: Declared ranges of the units' faults (issue 24 item 3, docs/model.md "Real units"): an 8-bit
#: axis spans 256 counts, so 8 counts per g is ±16 g and 127 is ±1 g; a MotionPlus scale is a
#: gain, its sign +1 or -1 (an axis reported reversed).
UNIT_CONSTRAINTS = {
    "counts_per_g": Interval(8.0, 127.0), "read_counts_per_g": Interval(8.0, 127.0),
}
GYRO_FAULT_CONSTRAINTS = {
    "scale": ListOf(ListOf(Interval(0.1, 10.0), n=3), n=3, what="units' [x, y, z] gains"),
    "sign": ListOf(ListOf(OneOf((1, -1)), n=3, what="signs"), n=3, what="units' [x, y, z] signs"),
}
#: The SPEC's unit: 32 counts per g (the simulator's default; real remotes have 24-27).
NOMINAL_COUNTS_PER_G = COUNTS_PER_G
UNIT_GAINS: tuple[tuple[float, float, float], ...] = ((1.0, 1.0, 1.0),) * 3
UNIT_SIGNS: tuple[tuple[int, int, int], ...] = ((1, 1, 1),) * 3
#: The largest scenario simulated (about 100 bytes a frame: a day at 30 ms is 2.9 M frames).
MAX_FRAMES = 1e8
FRAME_BYTES = 8 * (1 + 7 * 3 + 9 * 3) + 9


@dataclass(frozen=True)
class NoiseSpec:
    """Noise sources of a scenario (SPEC §3). Count-scale values are in WiiMote counts.

    Attributes:
        quantise: the estimator sees 8-bit counts (True) or exact readings (False).
        zero_offset: each unit's per-axis zero offset, uniform in ±zero_offset counts.
        idle_noise: standard deviation of per-sample Gaussian noise, in counts
            (the thesis saw ±2 counts, 0.06 g, at rest).
        mount_shift: standard deviation of each mount's position error (m).
        mount_tilt: standard deviation of each mount's orientation error (rad, per axis).
        counts_per_g: the units' 8-bit resolution, counts per g about the zero of 128 (the
            SPEC's 32; real remotes have 24-27, issue 24).
        read_counts_per_g: the counts per g the estimator's readings are converted with (None:
            the units' own, a calibration read right; 32 with ``counts_per_g`` 25: a remote
            taken as nominal, whose gravity then reads 25/32 g).
    """

    quantise: bool = True
    zero_offset: float = 0.0
    idle_noise: float = 0.0
    mount_shift: float = 0.0
    mount_tilt: float = 0.0
    counts_per_g: float = NOMINAL_COUNTS_PER_G
    read_counts_per_g: float | None = None

    def __post_init__(self) -> None:
        check_fields({k: getattr(self, k) for k in NOISE_CONSTRAINTS}, NOISE_CONSTRAINTS, "noise", ScenarioError)
        units = {k: getattr(self, k) for k in UNIT_CONSTRAINTS}
        if self.read_counts_per_g is None:  # None: read with the units' own
            del units["read_counts_per_g"]
        check_fields(units, UNIT_CONSTRAINTS, "noise", ScenarioError)

    @property
    def read_scale(self) -> float:
        """Counts per g the readings are converted with."""
        return self.counts_per_g if self.read_counts_per_g is None else self.read_counts_per_g


@dataclass(frozen=True)
class GyroSpec:
    """A MotionPlus on every unit, and its noise (issue 13): each counterpart of a
    :class:`NoiseSpec` field, in deg/s (the count scale changes with the range).

    Attributes:
        quantise: the estimator sees the rates of 14-bit counts (True) or exact rates plus noise.
        zero_offset: each unit's per-axis bias, uniform in ±zero_offset deg/s.
        noise: standard deviation of per-sample white noise (deg/s).
        drift: the bias's random walk, deg/s per √s.
        scale: per unit (upper, fore, hand) and axis (x, y, z), the MotionPlus's true gain over
            the one its rates are converted with (1.2: reads 20 % high; issue 24).
        sign: per unit and axis, +1, or -1 for an axis reported reversed.
    """

    quantise: bool = True
    zero_offset: float = 0.0
    noise: float = 0.0
    drift: float = 0.0
    scale: tuple[tuple[float, float, float], ...] = UNIT_GAINS
    sign: tuple[tuple[int, int, int], ...] = UNIT_SIGNS

    def __post_init__(self) -> None:
        check_fields({k: getattr(self, k) for k in GYRO_CONSTRAINTS}, GYRO_CONSTRAINTS, "gyro", ScenarioError)
        check_fields({k: getattr(self, k) for k in GYRO_FAULT_CONSTRAINTS}, GYRO_FAULT_CONSTRAINTS, "gyro",
                     ScenarioError)
        # canonical tuples, so equal faults hash, compare and digest alike
        object.__setattr__(self, "scale", tuple(tuple(float(v) for v in row) for row in self.scale))
        object.__setattr__(self, "sign", tuple(tuple(int(v) for v in row) for row in self.sign))

    @property
    def faulty(self) -> bool:
        """Whether any unit's gain or sign is off."""
        return self.scale != UNIT_GAINS or self.sign != UNIT_SIGNS


def spec_repr(spec: object) -> str:
    """The repr a spec's key digests: fields added for gyros are left out at their defaults,
    so every key from before them is unchanged."""
    text = repr(spec)
    for default in (f", counts_per_g={NOMINAL_COUNTS_PER_G!r}, read_counts_per_g=None)",
                    f", scale={UNIT_GAINS!r}, sign={UNIT_SIGNS!r})"):
        text = text.replace(default, ")")  # the units' faults (issue 24) at their defaults
    return text.replace(", gyro=None", "").replace(", calibration=0.0)", ")")


def check_frames(duration: float, dt: float, what: str = "duration", error: type[EvoError] = ScenarioError) -> None:
    """One error unless a stream of ``duration`` s at ``dt`` holds between two frames and
    :data:`MAX_FRAMES` (``what`` names the duration: a run's settings say scenario_duration)."""
    frames = duration / dt
    if frames < 1.0 - 1e-9:  # one frame: no estimator run, metric or heading drift has a stream
        raise error(f"{what} {duration:g} s is shorter than one dt ({dt:g} s): a scenario holds at least two frames")
    if frames > MAX_FRAMES:
        raise error(f"{what} / dt = {frames:.3g} frames (about {frames * FRAME_BYTES / 2**30:.1f} GiB); "
                    f"a scenario holds at most {MAX_FRAMES:g} frames")


@dataclass(frozen=True)
class ScenarioSpec:
    """Everything a simulated scenario depends on.

    Attributes:
        seed: the scenario's seed.
        regime: a name in :data:`REGIMES` (ignored when ``movement_time`` is set).
        movement_time: a fixed movement time T in seconds (fixed-T sweeps), or None.
        duration: seconds of motion.
        dt: frame interval in seconds (thesis: 30 ms).
        jitter: each frame time moves by up to ±jitter·dt (0 <= jitter < 0.5).
        noise: the noise sources.
        geometry: the true arm; the estimator is given ``geometry.nominal()``.
        name: a label for tables; not part of the simulation.
        gyro: a MotionPlus on each unit (None: accelerometers only).
        calibration: seconds held in the calibration pose at the start (0: none).
    """

    seed: int = 0
    regime: str = "all"
    movement_time: float | None = None
    duration: float = 60.0
    dt: float = 0.03
    jitter: float = 0.0
    noise: NoiseSpec = field(default_factory=NoiseSpec)
    geometry: ArmGeometry = field(default_factory=ArmGeometry)
    name: str = ""
    gyro: GyroSpec | None = None
    calibration: float = 0.0

    def __post_init__(self) -> None:
        values = {k: getattr(self, k) for k in SPEC_CONSTRAINTS}
        if self.movement_time is None:
            regime_range(self.regime)
            del values["movement_time"]
        check_fields(values, SPEC_CONSTRAINTS, error=ScenarioError)
        check_frames(self.duration, self.dt)

    @property
    def t_range(self) -> tuple[float, float]:
        if self.movement_time is not None:
            return (self.movement_time, self.movement_time)
        return regime_range(self.regime)

    @property
    def label(self) -> str:
        if self.name:
            return self.name
        speed = f"T{self.movement_time:g}" if self.movement_time is not None else self.regime
        return f"{speed}-s{self.seed}"

    @property
    def group(self) -> str:
        """What the scenario is aggregated under: its regime, or its fixed T."""
        return f"T{self.movement_time:g}" if self.movement_time is not None else self.regime

    def simulate(self) -> "Scenario":
        """The scenario of this spec (every kind of spec has this method)."""
        return simulate(self)

    def key(self) -> str:
        """A stable digest of the spec's content (for caches and file names), computed once."""
        return cached(self, "_key", lambda: hashlib.sha256(spec_repr(replace(self, name="")).encode()).hexdigest()[:16])


@dataclass(frozen=True, eq=False)
class Scenario:
    """A simulated scenario: its spec, its frames and the arm the estimator assumes."""

    spec: ScenarioSpec
    frames: Frames
    geometry: ArmGeometry

    def __len__(self) -> int:
        return len(self.frames)


def streams(seed: int) -> list[np.random.Generator]:
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)]


def gyro_stream(seed: int) -> np.random.Generator:
    """The gyro's own stream: the sixth child of the seed (the first five are unchanged)."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(6)[5])


def misplace(geometry: ArmGeometry, noise: NoiseSpec, rng: np.random.Generator) -> ArmGeometry:
    shift = rng.normal(0.0, 1.0, size=(3, 3)) * noise.mount_shift
    tilt = rng.normal(0.0, 1.0, size=(3, 3)) * noise.mount_tilt
    mounts = [tuple(np.asarray(m) + d) for m, d in zip(geometry.mounts, shift)]
    tilts = [tuple(np.asarray(t) + d) for t, d in zip(geometry.tilts, tilt)]
    return replace(
        geometry,
        mount_upper=mounts[0], mount_fore=mounts[1], mount_hand=mounts[2],
        tilt_upper=tilts[0], tilt_fore=tilts[1], tilt_hand=tilts[2],
    )


def frame_times(spec: ScenarioSpec, rng: np.random.Generator) -> np.ndarray:
    n = int(math.floor(spec.duration / spec.dt + 1e-9)) + 1
    t = np.arange(n) * spec.dt
    if spec.jitter > 0:
        t[1:] += rng.uniform(-spec.jitter, spec.jitter, size=n - 1) * spec.dt
    return t


#: Frames simulated at a time: long enough to amortise numpy's per-call cost, short
#: enough that a chunk's arrays stay in cache.
CHUNK = 8192


def sense(
    t: np.ndarray,
    angles: np.ndarray,
    rates: np.ndarray,
    accels: np.ndarray,
    true_geometry: ArmGeometry,
    noise: NoiseSpec,
    unit_rng: np.random.Generator,
    sample_rng: np.random.Generator,
    gyro: GyroSpec | None = None,
    gyro_rng: np.random.Generator | None = None,
) -> Frames:
    """Readings, counts and observed readings of a motion with known angles (N, 7) and
    their exact derivatives (the mocap path); gyro blocks too with ``gyro`` and its stream."""
    def chunk(sl: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return tuple(np.ascontiguousarray(x[sl].T) for x in (angles, rates, accels))

    frames = _sense_chunks(t, chunk, true_geometry, noise, unit_rng, sample_rng)
    return sense_gyro(frames, true_geometry, gyro, gyro_rng) if gyro is not None else frames


def sense_gyro(frames: Frames, true_geometry: ArmGeometry, gyro: GyroSpec, rng: np.random.Generator) -> Frames:
    """``frames`` with the MotionPlus blocks of its true motion added (nothing else changes).

    Per unit and axis: a bias uniform in ±zero_offset plus a random walk of ``drift`` per √s,
    plus white noise; then the range switch, 14-bit counts and their rates (or, unquantised,
    the noisy rates themselves)."""
    n = len(frames)
    exact = np.empty((n, 3, 3))
    for lo in range(0, n, CHUNK):
        sl = slice(lo, lo + CHUNK)
        exact[sl] = sensor_angular_velocity(frames.angles[sl], frames.rates[sl], true_geometry)
    deg = math.pi / 180.0
    bias = rng.uniform(-1.0, 1.0, size=(3, 3)) * gyro.zero_offset * deg
    error = np.broadcast_to(bias, (n, 3, 3)).copy()
    if gyro.drift > 0 and n > 1:
        steps = rng.normal(0.0, 1.0, size=(n - 1, 3, 3)) * np.sqrt(np.diff(frames.t))[:, None, None]
        error[1:] += np.cumsum(steps, axis=0) * gyro.drift * deg
    if gyro.noise > 0:
        error += rng.normal(0.0, gyro.noise * deg, size=(n, 3, 3))
    measured = exact + error if not gyro.faulty else exact * gain(gyro) + error
    counts, slow = counts_from_rate(measured)
    observed = rate_from_counts(counts, slow) if gyro.quantise else measured
    return replace(frames, gyro=observed, gyro_truth=exact, gyro_counts=counts, gyro_slow=slow)


def gain(gyro: GyroSpec) -> np.ndarray:
    """Each unit's and axis's MotionPlus gain times its sign (3, 3): what the true rate is
    multiplied by before the bias and noise (a unit's fault is in its sensor, not its noise)."""
    return np.asarray(gyro.scale, float) * np.asarray(gyro.sign, float)


def _sense_chunks(t, motion, true_geometry, noise, unit_rng, sample_rng) -> Frames:
    n = len(t)
    angles, rates, accels = (np.empty((n, 7)) for _ in range(3))
    readings, observed = np.empty((n, 3, 3)), np.empty((n, 3, 3))
    counts = np.empty((n, 3, 3), dtype=np.uint8)
    offset = unit_rng.uniform(-1.0, 1.0, size=(3, 3)).T[:, :, None] * noise.zero_offset
    for lo in range(0, n, CHUNK):
        sl = slice(lo, lo + CHUNK)
        a, da, dda = motion(sl)
        r = sensor_readings_first(a, da, dda, true_geometry, G)  # (3 xyz, 3 sensors, m)
        count_noise = offset
        if noise.idle_noise > 0:
            count_noise = offset + sample_rng.normal(0.0, noise.idle_noise, size=r.shape)
        if noise.counts_per_g == NOMINAL_COUNTS_PER_G and noise.read_counts_per_g is None:
            raw = counts_float(r) + count_noise
            c = np.clip(np.trunc(raw + 0.5), 0, 255)
            o = dequantise(c) if noise.quantise else r + count_noise * (G / COUNTS_PER_G)
        else:  # a unit of another resolution, its readings converted at read_scale counts per g
            raw = ZERO_COUNT + noise.counts_per_g * r / G + count_noise
            c = np.clip(np.trunc(raw + 0.5), 0, 255)
            o = ((c if noise.quantise else raw) - ZERO_COUNT) * (G / noise.read_scale)
        readings[sl], counts[sl], observed[sl] = r.transpose(2, 1, 0), c.transpose(2, 1, 0), o.transpose(2, 1, 0)
        angles[sl], rates[sl], accels[sl] = a.T, da.T, dda.T
    return Frames(t=t, observed=observed, angles=angles, rates=rates, accels=accels,
                  readings=readings, counts=counts)


def simulate(spec: ScenarioSpec) -> Scenario:
    """Simulate a scenario: a pure function of ``spec``."""
    motion_rng, time_rng, unit_rng, sample_rng, mount_rng = streams(spec.seed)
    plan = plan_movements(motion_rng, spec.geometry.limits, spec.duration, spec.t_range)
    if spec.calibration > 0:
        plan = with_calibration(plan, np.asarray(CALIBRATION_POSE), spec.calibration)
    t = frame_times(spec, time_rng)
    true_geometry = misplace(spec.geometry, spec.noise, mount_rng)
    frames = _sense_chunks(t, lambda sl: evaluate_plan(plan, t[sl]), true_geometry, spec.noise,
                           unit_rng, sample_rng)
    if spec.gyro is not None:
        frames = sense_gyro(frames, true_geometry, spec.gyro, gyro_stream(spec.seed))
    return Scenario(spec=spec, frames=frames, geometry=spec.geometry.nominal())
