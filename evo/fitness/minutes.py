"""Error per minute of a long stream, and scores without the calibration hold (issue 24 item 2;
docs/model.md "Kalman with gyros").

A filter with gyros can score well over a stream and still be drifting away: the mean hides
the fifth minute behind the first. Per minute of a stream (minute 1 begins where the
calibration hold ends, or at the first frame without one) this gives the raw end-point MAE
(the ``positions_mae`` of :mod:`evo.fitness.metrics`, elbow, wrist and tip pooled) and the
mean |heading error| (:mod:`evo.report.drift`, degrees). The frames of the hold are in no
minute: they are the calibration pose, which a filter starting from it gets right by
construction.

A minute the stream does not fill (its last frame earlier than a frame interval before the
minute's end) is kept and marked partial with the seconds it covers; a stream shorter than
a minute after its hold therefore has one partial minute, and one with no frame after its
hold has none (:func:`minutes_note` says so in one line).

:func:`without_hold` is the raw end-point MAE and mean heading error of the frames after the
hold: the scores that do not count the hold's easy frames. :func:`long_columns` is what
``evo evaluate`` and ``evo compare`` add to a set's figures: the per-minute columns when a
stream fills two minutes, the without-hold ones when a stream starts with a hold, else none.

Pure functions of arrays; ``evo evaluate`` and ``evo compare`` call them per scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.arm.kinematics import end_points
from evo.fitness.metrics import frame_errors
from evo.report.drift import signed_heading_from_ends

#: Seconds of a "minute".
MINUTE_S = 60.0
#: The most minutes a table shows (a 30-minute stream's per-minute figures are the bench's).
MAX_MINUTES = 30


@dataclass(frozen=True)
class MinuteErrors:
    """One stream's error per minute after its hold.

    Attributes:
        start: the time minute 1 begins (s): the first frame's time plus the hold.
        spans: per minute, the seconds from its start to its last frame (about 60 when full).
        full: per minute, whether the stream fills it.
        positions_mae: per minute, the raw end-point MAE (m).
        heading_mae: per minute, the mean |heading error| (degrees).
    """

    start: float
    spans: tuple[float, ...]
    full: tuple[bool, ...]
    positions_mae: tuple[float, ...]
    heading_mae: tuple[float, ...]

    @property
    def minutes(self) -> int:
        return len(self.spans)


def hold_of(spec: object) -> float:
    """The seconds of calibration hold a scenario spec starts with (0 without one)."""
    return float(getattr(spec, "calibration", 0.0) or 0.0)


def minute_errors(t: np.ndarray, true_angles: np.ndarray, est_angles: np.ndarray, geometry: ArmGeometry,
                  hold: float = 0.0, minute: float = MINUTE_S) -> MinuteErrors:
    """The per-minute figures of one estimate (N, 7) against the truth (N, 7) at times t (N,).

    Args:
        t: frame times, increasing.
        true_angles, est_angles: the true and estimated angles.
        geometry: the arm the end points are computed on.
        hold: seconds of calibration hold at the start, left out of every minute.
        minute: seconds per minute (tests use shorter ones).
    """
    t = np.asarray(t, dtype=float)
    if not (len(t) == len(true_angles) == len(est_angles)):
        raise ValueError(f"{len(t)} frame times for {len(true_angles)} true and {len(est_angles)} estimated frames")
    if minute <= 0 or hold < 0:
        raise ValueError(f"minute must be positive and hold not negative, got {minute}, {hold}")
    start = float(t[0]) + hold if len(t) else hold
    after = t >= start - 1e-9
    if not after.any():
        return MinuteErrors(start, (), (), (), ())
    ta = t[after]
    ends_true = end_points(np.asarray(true_angles)[after], geometry)
    ends_est = end_points(np.asarray(est_angles)[after], geometry)
    dist = np.linalg.norm(ends_est - ends_true, axis=2).mean(axis=1)
    heading = np.abs(signed_heading_from_ends(ends_true, ends_est))
    step = float(np.median(np.diff(ta))) if len(ta) > 1 else 0.0
    # A frame on a minute's end (t = start + k·minute) belongs to minute k: the last minute of a
    # stream of whole minutes is not followed by a one-frame minute.
    index = np.maximum(np.ceil((ta - start) / minute - 1e-9) - 1, 0).astype(int)
    spans, full, pos, head = [], [], [], []
    for k in range(min(int(index[-1]) + 1, MAX_MINUTES)):
        sel = index == k
        if not sel.any():  # a gap in the stream longer than a minute
            spans.append(0.0), full.append(False), pos.append(math.nan), head.append(math.nan)
            continue
        end = start + (k + 1) * minute
        spans.append(float(ta[sel][-1] - (start + k * minute)))
        full.append(bool(ta[sel][-1] >= end - 1.5 * step - 1e-9))
        pos.append(float(dist[sel].mean()))
        head.append(float(heading[sel].mean()))
    return MinuteErrors(start, tuple(spans), tuple(full), tuple(pos), tuple(head))


def mean_minutes(per: Sequence[MinuteErrors]) -> dict[str, float]:
    """The scenarios' per-minute figures averaged with equal weight per scenario that has the
    minute, as table columns ``minute_<k>_positions_mae`` and ``minute_<k>_heading_mae`` (k from 1)."""
    n = max((p.minutes for p in per), default=0)
    out: dict[str, float] = {}
    for k in range(n):
        for what in ("positions_mae", "heading_mae"):
            vals = [getattr(p, what)[k] for p in per if p.minutes > k and math.isfinite(getattr(p, what)[k])]
            out[f"minute_{k + 1}_{what}"] = float(np.mean(vals)) if vals else math.nan
    return out


def minutes_note(per: Sequence[MinuteErrors], labels: Sequence[str]) -> str | None:
    """One line naming the streams whose minutes are not all full ("" -> None when all are)."""
    short = []
    for p, label in zip(per, labels):
        if not p.minutes:
            short.append(f"{label} (no frame after its hold)")
        elif not p.full[-1]:
            short.append(f"{label} (minute {p.minutes} partial: {p.spans[-1]:.1f} s)")
    if not short:
        return None
    return f"note: per-minute figures of streams that do not fill their last minute: {', '.join(short)}"


def is_long(per: Sequence[MinuteErrors]) -> bool:
    """Whether per-minute figures say more than the stream's mean: a stream fills two minutes."""
    return any(p.minutes >= 2 and p.full[1] for p in per)


@dataclass(frozen=True)
class HoldFree:
    """Raw figures of the frames after the hold (the hold's frames are the calibration pose).

    Attributes:
        frames: frames after the hold.
        positions_mae: end-point MAE (m).
        heading_mae: mean |heading error| (degrees).
    """

    frames: int
    positions_mae: float
    heading_mae: float


def without_hold(t: np.ndarray, true_angles: np.ndarray, est_angles: np.ndarray, geometry: ArmGeometry,
                 hold: float) -> HoldFree:
    """The raw end-point MAE and mean heading error of the frames at or after ``t[0] + hold``."""
    t = np.asarray(t, dtype=float)
    after = t >= (t[0] + hold - 1e-9 if len(t) else 0.0)
    if not after.any():
        return HoldFree(0, math.nan, math.nan)
    ta, ea = np.asarray(true_angles)[after], np.asarray(est_angles)[after]
    dist = frame_errors(ta, ea, geometry)[1].mean(axis=1)
    heading = np.abs(signed_heading_from_ends(end_points(ta, geometry), end_points(ea, geometry)))
    return HoldFree(int(after.sum()), float(dist.mean()), float(heading.mean()))


def may_be_long(scenarios: Sequence) -> bool:
    """Whether some scenario's frames after its hold span nearly two minutes (a cheap test
    before :func:`is_long`'s exact one)."""
    return any(len(sc.frames.t) and float(sc.frames.t[-1] - sc.frames.t[0]) - hold_of(sc.spec) >= 2 * MINUTE_S - 1.0
               for sc in scenarios)


def long_columns(scenarios: Sequence, estimates: Sequence[np.ndarray]) -> dict[str, float]:
    """The table columns of one estimator's estimates on scenarios (anything with ``frames``,
    ``geometry`` and ``spec``): the per-minute ones (:func:`mean_minutes`) when a stream fills
    two minutes, the without-hold ones (:func:`mean_without_hold`) when a stream starts with a
    hold; {} for neither (every set of 60-s streams without a hold: its table is unchanged)."""
    out: dict[str, float] = {}
    if may_be_long(scenarios):  # else no stream fills two minutes: skip the work
        per = [minute_errors(sc.frames.t, sc.frames.angles, e, sc.geometry, hold_of(sc.spec))
               for sc, e in zip(scenarios, estimates)]
        if is_long(per):
            out.update(mean_minutes(per))
    if any(hold_of(sc.spec) > 0 for sc in scenarios):
        out.update(mean_without_hold([without_hold(sc.frames.t, sc.frames.angles, e, sc.geometry, hold_of(sc.spec))
                                      for sc, e in zip(scenarios, estimates)]))
    return out


def mean_without_hold(per: Sequence[HoldFree]) -> dict[str, float]:
    """Frame-pooled over scenarios (as the raw ``positions_mae``): ``no_hold_positions_mae``,
    ``no_hold_heading_mae``."""
    frames = sum(p.frames for p in per)
    if not frames:
        return {"no_hold_positions_mae": math.nan, "no_hold_heading_mae": math.nan}
    return {"no_hold_positions_mae": float(sum(p.positions_mae * p.frames for p in per if p.frames) / frames),
            "no_hold_heading_mae": float(sum(p.heading_mae * p.frames for p in per if p.frames) / frames)}
