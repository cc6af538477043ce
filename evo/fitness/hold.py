"""The calibration-hold check: what a stream's first seconds at rest in the calibration pose
say about its units (issue 24 item 3; docs/model.md "Real units").

A gyro config's estimator takes the stream's first ``hold`` seconds as the arm at rest in
:data:`~evo.arm.geometry.CALIBRATION_POSE` (``start = "calibration"``). From those frames, and
from the motion after them, this module checks what can be checked, per unit:

- the hold itself: enough frames, at rest (readings steady, gyro rates steady), and the
  readings' direction that of gravity in the calibration pose; a missing or disturbed hold is
  said, never silently taken as the reference;
- the gravity magnitude |s| against 9.81 m/s²: an accelerometer of 24-27 counts per g read as
  the SPEC's nominal 32 reads 0.75-0.84 g (refused without gyros, said with them: measured);
- the gyro rates at rest (the bias the estimator subtracts), said when implausibly large;
- once the motion starts, each gyro axis's gain and sign against the accelerometer's rotation:
  a direction fixed in the world (gravity, while the linear acceleration is small) turns in
  the unit's frame as ds/dt = s × ω, so the least-squares k in ds/dt = Σ_a k_a ω_a (s × e_a)
  is 1/gain per axis (-1: the axis reversed);
- saturation: accelerometer counts at 0 or 255, MotionPlus counts at the ends of the fast range.

:func:`check_hold` returns :class:`Finding`s; :func:`refusal` is the one line of those the
estimator cannot survive (thresholds below, set by bench/units.py's table), raised as
:class:`UnitFaultError` by the commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from evo.arm.geometry import CALIBRATION_POSE, SENSOR_NAMES, ArmGeometry
from evo.arm.gyro import MAX_COUNT, MIN_COUNT
from evo.arm.kinematics import sensor_readings
from evo.arm.sensor import G
from evo.errors import StreamError

#: Frames the hold needs at least, per unit (a second at 100 Hz is 100; at the thesis's 30 ms, 33).
MIN_HOLD_FRAMES = 10
#: At rest: each axis's reading varies by at most this (m/s², std; idle noise is ~0.3-0.4).
REST_STD = 1.2
#: At rest: the gyro rates, less their median, stay within this (rad/s; 15 deg/s).
REST_RATE = math.radians(15.0)
#: The hold's readings point within this of gravity in the calibration pose (rad; mounts and
#: straps tilt a unit by a few degrees).
POSE_ANGLE = math.radians(30.0)
#: |s| at rest within this fraction of 1 g (a unit's zero offsets of a few counts move it by
#: up to ~7 % at 32 counts per g; a 27-counts-per-g remote read as 32 is off by 16 %).
GRAVITY_TOLERANCE = 0.10
#: Without a hold, a unit counts as still where every axis varies by less than STEADY_STD
#: (m/s², std) over STEADY_WINDOW seconds.
STEADY_STD = 0.4
STEADY_WINDOW = 0.5
#: A gyro's rest rate beyond this is said (rad/s; MotionPlus zeros are within ~20 deg/s).
BIAS_NOTE = math.radians(30.0)
#: The gain fit: seconds of motion after the hold it uses (a drifting bias, 0.05 deg/s per √s,
#: turns the integrated rates by ~3° in 20 s), the window its readings are averaged over (s),
#: the frames it needs, an axis's RMS rate (rad/s) below which its gain is not judged, and
#: the gains it tries.
FIT_SECONDS = 30.0
FIT_WINDOW = 2.0
MIN_FIT_FRAMES = 100
MIN_RATE = 0.2
GAIN_GRID = np.round(np.arange(0.5, 1.5001, 0.01), 3)
#: An axis is reversed when reversing it brings the cost below this fraction of the cost as read.
SIGN_MARGIN = 0.5
#: A unit's gain k (1/its MotionPlus's true gain) further than this from 1 is refused. The fit
#: is within ±5 % on fault-free held-out streams; bench/units.py measured even ±5 % as costly
#: (docs/model.md "Real units"), so this catches ±10 % and more, not ±5 %.
GAIN_TOLERANCE = 0.08


class UnitFaultError(StreamError):
    """A stream whose units the estimator cannot survive, or whose calibration hold is
    missing or disturbed (the one line names the unit and the fault)."""


@dataclass(frozen=True)
class Finding:
    """One thing the hold says about a unit.

    Attributes:
        unit: "upper", "fore" or "hand" ("" for the stream).
        fault: "hold-missing", "hold-disturbed", "pose", "gravity", "gravity-unjudged", "gyro-bias",
            "gyro-sign", "gyro-scale", "saturation" or "gyro-saturation".
        text: what it is, for people (one clause).
        refuse: the estimator cannot survive it (or its reference would be wrong).
    """

    unit: str
    fault: str
    text: str
    refuse: bool

    def line(self) -> str:
        return f"{self.unit}: {self.text}" if self.unit else self.text


def calibration_gravity(geometry: ArmGeometry) -> np.ndarray:
    """Each unit's reading (3, 3) m/s² at rest in the calibration pose on ``geometry``."""
    pose = np.asarray(CALIBRATION_POSE, float)[None, :]
    zero = np.zeros_like(pose)
    return sensor_readings(pose, zero, zero, geometry, G)[0]


def hold_frames(t: np.ndarray, hold: float) -> int:
    """How many frames lie in the first ``hold`` seconds of ``t``."""
    return int(np.sum(np.asarray(t) < t[0] + hold)) if len(t) else 0


def _hold_findings(unit: str, s: np.ndarray, w: np.ndarray | None, expected: np.ndarray | None) -> list[Finding]:
    """The hold's findings for one unit: s (n, 3) readings, w (n, 3) rates or None, the
    pose's gravity (3,) or None (the pose is not checked)."""
    seen = np.all(np.isfinite(s), axis=1)
    if seen.sum() < MIN_HOLD_FRAMES:
        return [Finding(unit, "hold-missing", f"only {int(seen.sum())} readings in the calibration hold "
                                               f"(need {MIN_HOLD_FRAMES}): no reference to start from", True)]
    s = s[seen]
    out = []
    spread = float(np.max(np.std(s, axis=0)))
    if spread > REST_STD:
        out.append(Finding(unit, "hold-disturbed", f"the calibration hold is disturbed (readings vary by "
                                                  f"{spread:.2f} m/s², at rest under {REST_STD:g}): hold still", True))
    if w is not None:
        w = w[np.all(np.isfinite(w), axis=1)]
        if len(w) >= MIN_HOLD_FRAMES:
            moved = float(np.max(np.abs(w - np.median(w, axis=0))))
            if moved > REST_RATE:
                out.append(Finding(unit, "hold-disturbed", f"the calibration hold is disturbed (the gyro turns "
                                                          f"{math.degrees(moved):.0f} deg/s): hold still", True))
            bias = np.mean(w, axis=0)
            if float(np.max(np.abs(bias))) > BIAS_NOTE:
                axis = "xyz"[int(np.argmax(np.abs(bias)))]
                out.append(Finding(unit, "gyro-bias", f"the gyro's {axis} rate at rest is "
                                                      f"{math.degrees(float(np.max(np.abs(bias)))):.0f} deg/s "
                                                      f"(subtracted; a MotionPlus's is within ~20)", False))
        else:
            out.append(Finding(unit, "hold-missing", f"only {len(w)} gyro rates in the calibration hold "
                                                     f"(need {MIN_HOLD_FRAMES}): no gyro zero to start from", True))
    mean = np.mean(s, axis=0)
    size = float(np.linalg.norm(mean))
    if size > 0 and expected is not None:
        cos = float(np.dot(mean, expected) / (size * np.linalg.norm(expected)))
        angle = math.acos(max(-1.0, min(1.0, cos)))
        if angle > POSE_ANGLE:
            out.append(Finding(unit, "pose", f"not in the calibration pose (gravity {math.degrees(angle):.0f} deg "
                                             f"from the pose's; arm hanging, remote pointing forward)", True))
    ratio = size / G
    if abs(ratio - 1.0) > GRAVITY_TOLERANCE:
        # measured (docs/model.md "Real units"): a gyro config survives it, accelerometers alone do not
        out.append(Finding(unit, "gravity", f"gravity reads {ratio:.2f} g at rest (about {32 * ratio:.0f} counts per "
                                            f"g taken as 32?): its accelerometer calibration is wrong"
                                            + ("; the gyros carry the estimate" if w is not None else ""), w is None))
    return out


def _rodrigues(phi: np.ndarray) -> np.ndarray:
    """exp([φ]×) of rotation vectors φ (..., 3) -> (..., 3, 3)."""
    angle = np.linalg.norm(phi, axis=-1)[..., None, None]
    k = np.zeros((*phi.shape[:-1], 3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -phi[..., 2], phi[..., 1], -phi[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = phi[..., 2], -phi[..., 1], phi[..., 0]
    small = angle < 1e-8
    a = np.where(small, 1.0, np.sin(angle) / np.where(small, 1.0, angle))
    b = np.where(small, 0.5, (1 - np.cos(angle)) / np.where(small, 1.0, angle) ** 2)
    return np.eye(3) + a * k + b * (k @ k)


def gravity_cost(t: np.ndarray, s: np.ndarray, w: np.ndarray, gains: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """For each unit and candidate axis gains (U, C, 3): the mean squared distance (m/s²)² of
    the window-averaged readings s (n, U, 3), turned back into the hold's frame by the rates
    w (n, U, 3) rad/s times the gains and integrated, from the hold's gravity ``rest`` (U, 3).

    Over a window, the world's mean specific force is g plus the change of velocity over the
    window's length, so with the right gains the turned-back readings average to the hold's
    gravity whatever the linear accelerations; a reversed axis or a wrong scale turns them away.
    Returns (U, C).
    """
    n = len(t)
    dt = np.diff(t, prepend=t[0])
    rot = np.broadcast_to(np.eye(3), (*gains.shape[:2], 3, 3)).copy()
    turned = np.empty((n, *gains.shape))
    for i in range(n):
        if i:
            rot = rot @ _rodrigues(gains * (w[i - 1] * dt[i])[:, None, :])
        turned[i] = np.einsum("ucij,uj->uci", rot, s[i])
    width = max(1, min(n, int(round(FIT_WINDOW / max(float(np.median(dt[1:])), 1e-6))))) if n > 1 else 1
    csum = np.cumsum(np.concatenate([np.zeros((1, *gains.shape)), turned]), axis=0)
    mean = (csum[width:] - csum[:-width]) / width
    return np.mean(np.sum((mean - rest[:, None, :]) ** 2, axis=-1), axis=0)


def fit_gains(t: np.ndarray, s: np.ndarray, w: np.ndarray, rest: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each unit's gyro signs per axis and its common gain: what the rates w (n, U, 3) rad/s
    (less their zero) must be multiplied by for the readings s (n, U, 3) to stay consistent
    with the hold's gravity ``rest`` (U, 3), over the first :data:`FIT_SECONDS` of frames where
    every unit has a reading and a rate.

    First the signs (the best of the eight combinations of reversed axes, if clearly better
    than none), then one gain per
    unit over :data:`GAIN_GRID` with those signs (one gain is far better determined than three).

    Returns:
        signs (U, 3) of +1/-1 (0: the axis barely turned, not judged) and the gains k (U,)
        (1/the gyro's true gain; NaN: too little motion).
    """
    t, s, w = np.asarray(t, float), np.asarray(s, float), np.asarray(w, float)
    units = s.shape[1] if s.ndim == 3 else 0
    none = (np.zeros((units, 3)), np.full(units, np.nan))
    if len(t) == 0:
        return none
    keep = (t < t[0] + FIT_SECONDS) & np.all(np.isfinite(s), axis=(1, 2)) & np.all(np.isfinite(w), axis=(1, 2))
    t, s, w = t[keep], s[keep], w[keep]
    if len(t) < MIN_FIT_FRAMES:
        return none
    # every combination of reversed axes (the first: none), the best if clearly better than none
    combos = np.array([[1.0 - 2.0 * ((c >> a) & 1) for a in range(3)] for c in range(8)])
    cost = gravity_cost(t, s, w, np.broadcast_to(combos, (units, 8, 3)).copy(), rest)
    best = np.argmin(cost, axis=1)
    best[cost[np.arange(units), best] >= SIGN_MARGIN * cost[:, 0]] = 0
    signs = combos[best]
    signs[np.sqrt(np.mean(w ** 2, axis=0)) < MIN_RATE] = 0.0  # an axis that barely turned cannot be judged
    cand = GAIN_GRID[None, :, None] * np.where(signs == 0, 1.0, signs)[:, None, :]
    k = GAIN_GRID[np.argmin(gravity_cost(t, s, w, cand, rest), axis=1)]
    return signs, k


def _gain_findings(unit: str, signs: np.ndarray, k: float) -> list[Finding]:
    out = [Finding(unit, "gyro-sign", f"its gyro's {'xyz'[a]} axis turns against the accelerometer's rotation: "
                                      f"the axis is reversed", True) for a in range(3) if signs[a] < 0]
    if not out and np.isfinite(k) and abs(k - 1.0) > GAIN_TOLERANCE:
        out.append(Finding(unit, "gyro-scale", f"its gyro reads {100 * (1 / k - 1):+.0f} % against the "
                                               f"accelerometer's rotation (beyond ±{100 * GAIN_TOLERANCE:.0f} %): "
                                               f"its MotionPlus scale is wrong", True))
    return out


def check_hold(t: np.ndarray, observed: np.ndarray, geometry: ArmGeometry, hold: float,
               gyro: np.ndarray | None = None, counts: np.ndarray | None = None,
               gyro_counts: np.ndarray | None = None, pose: bool = True) -> list[Finding]:
    """What a stream's calibration hold and motion say about its units.

    Args:
        t: frame times (N,) s.
        observed: readings (N, 3, 3) m/s² in the model's axes (NaN: no sample).
        geometry: the arm the estimator assumes (for gravity in the calibration pose).
        hold: seconds at the start held in the calibration pose (0: none expected: only
            saturation is checked).
        gyro: rates (N, 3, 3) rad/s, or None.
        counts: accelerometer counts (N, 3, 3) 0..255, for saturation (None: not checked).
        gyro_counts: MotionPlus counts (N, 3, 3), for saturation (None: not checked).
        pose: check the hold's gravity against the calibration pose's (False: only at rest).
    """
    t = np.asarray(t, float)
    out: list[Finding] = []
    if hold > 0:
        if len(t) == 0 or t[-1] - t[0] < hold:
            span = 0.0 if len(t) == 0 else t[-1] - t[0]
            return [Finding("", "hold-missing", f"the stream ({span:.2f} s) is shorter than its calibration hold "
                                                f"({hold:g} s)", True)]
        k0 = hold_frames(t, hold)
        expected = calibration_gravity(geometry)
        held = []
        for u, unit in enumerate(SENSOR_NAMES):
            found = _hold_findings(unit, observed[:k0, u], None if gyro is None else gyro[:k0, u],
                                   expected[u] if pose else None)
            out += found
            held.append(not any(f.fault.startswith("hold") for f in found))
        if gyro is not None and all(held):  # the gains need every unit's zero and gravity
            zero = np.nanmean(gyro[:k0], axis=0)
            rest = np.nanmean(observed[:k0], axis=0)
            signs, k = fit_gains(t[k0:], observed[k0:], gyro[k0:] - zero, rest)
            for u, unit in enumerate(SENSOR_NAMES):
                out += _gain_findings(unit, signs[u], k[u])
    out += _saturation(counts, gyro_counts, gyro)
    return out


def _saturation(counts: np.ndarray | None, gyro_counts: np.ndarray | None,
                gyro: np.ndarray | None = None) -> list[Finding]:
    """Units whose accelerometer counts reach 0 or 255, or whose MotionPlus counts reach the
    ends of their range where a rate was read (a frame without an M+ sample has count 0)."""
    out = []
    for arr, lo, hi, fault, what in ((counts, 0, 255, "saturation", "accelerometer"),
                                     (gyro_counts, MIN_COUNT, MAX_COUNT, "gyro-saturation", "gyro")):
        if arr is None:
            continue
        a = np.asarray(arr, float)
        hit = (a <= lo) | (a >= hi)
        if fault == "gyro-saturation" and gyro is not None:
            hit &= np.isfinite(np.asarray(gyro, float))
        for u, unit in enumerate(SENSOR_NAMES):
            n = int(np.any(hit[:, u], axis=1).sum())
            if n:
                out.append(Finding(unit, fault, f"its {what} is saturated in {n} of {len(a)} frames "
                                                f"({100 * n / len(a):.1f} %; readings there are clipped)", False))
    return out


def refusal(findings: list[Finding], source: str) -> str | None:
    """The one line refusing ``source`` for the findings the estimator cannot survive, or None."""
    bad = [f for f in findings if f.refuse]
    if not bad:
        return None
    return f"{source}: refused: " + "; ".join(f.line() for f in bad)


def notes(findings: list[Finding]) -> list[str]:
    """The findings that are said but not refused, one line each."""
    return [f.line() for f in findings if not f.refuse]


def steady_gravity(t: np.ndarray, observed: np.ndarray) -> list[Finding]:
    """Without a hold: each unit's |s| over its steady frames (every axis within
    :data:`STEADY_STD` over :data:`STEADY_WINDOW` s), where it is gravity alone, against 1 g."""
    t = np.asarray(t, float)
    out = []
    if len(t) < 2:
        return out
    width = max(3, int(round(STEADY_WINDOW / max(float(np.median(np.diff(t))), 1e-6))))
    if len(t) < width + MIN_HOLD_FRAMES:
        return out
    for u, unit in enumerate(SENSOR_NAMES):
        s = np.asarray(observed[:, u], float)
        seen = np.all(np.isfinite(s), axis=1)
        x = np.where(seen[:, None], s, 0.0)
        # each window's mean and std per axis from running sums (memory linear in the stream)
        c1, c2, cn = (np.concatenate([np.zeros((1,) + a.shape[1:]), np.cumsum(a, axis=0)])
                      for a in (x, x ** 2, seen.astype(float)))
        full = (cn[width:] - cn[:-width]) == width
        mean = (c1[width:] - c1[:-width]) / width
        var = np.maximum((c2[width:] - c2[:-width]) / width - mean ** 2, 0.0)
        steady = full & np.all(var < STEADY_STD ** 2, axis=1)
        if steady.sum() < MIN_HOLD_FRAMES:
            out.append(Finding(unit, "gravity-unjudged", f"never still for {STEADY_WINDOW:g} s: its accelerometer "
                                                         f"calibration (gravity at rest) cannot be checked", False))
            continue
        size = float(np.median(np.linalg.norm(mean[steady], axis=1))) / G
        if abs(size - 1.0) > GRAVITY_TOLERANCE:
            out.append(Finding(unit, "gravity", f"gravity reads {size:.2f} g while the unit is still (about "
                                                f"{32 * size:.0f} counts per g taken as 32?): its accelerometer "
                                                f"calibration is wrong", True))
    return out


def config_hold(config: object) -> tuple[float, bool]:
    """The seconds of calibration hold a configuration takes as its reference, and whether it
    takes the calibration pose too (a Kalman config's ``start = "calibration"``) or only the
    gyro's zero (a climber's ``[gyro] calibration``); (0, False): none."""
    if getattr(config, "start", None) == "calibration":
        return float(getattr(config, "calibration")), True
    uses = getattr(config, "uses_gyro", False)  # the climber's ClimberEstimatorConfig: a property
    if (uses() if callable(uses) else bool(uses)) and getattr(config, "gyro_calibration", 0.0) > 0:
        return float(getattr(config, "gyro_calibration")), False
    return 0.0, False


def check_stream(config: object, frames, geometry: ArmGeometry, source: str) -> list[str]:
    """Check a stream (:class:`~evo.fitness.frames.Frames`) before ``config`` runs on it:
    its calibration hold when the config takes one as its reference, else the gravity of its
    still frames; the MotionPlus gains and signs, and saturation. Raises
    :class:`UnitFaultError` with the one line of what is refused; returns the notes."""
    hold, pose = config_hold(config)
    gyro = frames.gyro if hold > 0 else None
    if hold > 0:
        found = check_hold(frames.t, frames.observed, geometry, hold, gyro, frames.counts,
                           frames.gyro_counts, pose=pose)
    else:
        found = steady_gravity(frames.t, frames.observed) + _saturation(frames.counts, frames.gyro_counts,
                                                                        frames.gyro)
    line = refusal(found, source)
    if line:
        raise UnitFaultError(line)
    return notes(found)


@dataclass
class StreamCheck:
    """:func:`check_stream` on a live stream as it comes (``evo live``): the hold's checks once
    the config's hold is over, then the MotionPlus gains, gravity of still frames and
    saturation once :data:`FIT_SECONDS` more have come; it then stops looking.

    :meth:`push` raises :class:`UnitFaultError` (the one line) for what is refused and hands
    each note to ``say`` once.
    """

    config: object
    geometry: ArmGeometry
    source: str
    say: Callable[[str], None] = print
    frames: list[tuple[float, np.ndarray, np.ndarray | None]] = field(default_factory=list)
    stage: int = 0
    said: set[str] = field(default_factory=set)

    def push(self, t: float, readings: np.ndarray, gyro: np.ndarray | None) -> None:
        """One frame: time (s), readings (3, 3) m/s², rates (3, 3) rad/s or None."""
        if self.stage >= 2:
            return
        self.frames.append((t, np.array(readings, float), None if gyro is None else np.array(gyro, float)))
        hold = config_hold(self.config)[0]
        span = t - self.frames[0][0]
        if self.stage == 0 and hold > 0 and span >= hold:
            self._check()
            self.stage = 1
        if span >= hold + FIT_SECONDS:
            self._check()
            self.stage, self.frames = 2, []

    def _check(self) -> None:
        from evo.fitness.frames import Frames

        t = np.array([f[0] for f in self.frames])
        gyro = None if any(f[2] is None for f in self.frames) else np.stack([f[2] for f in self.frames])
        frames = Frames(t=t, observed=np.stack([f[1] for f in self.frames]), gyro=gyro)
        for note in check_stream(self.config, frames, self.geometry, self.source):
            if note not in self.said:
                self.said.add(note)
                self.say(f"note: {note}")
