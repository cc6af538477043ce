"""Heading drift: the heading error of an estimate over time and how fast it grows (issue 13,
"what gyros buy"; SPEC §6; thesis: "Experimental results").

The heading error of a frame is the turn about the vertical through the shoulder between the
estimated and the true elbow, wrist and tip (:func:`evo.fitness.aligned.heading_angles`):
accelerometers cannot observe it, so an accelerometer-only estimator's heading wanders, and a
gyro is what can hold it. Here it is signed — the estimate's heading minus the truth's, in
degrees, wrapped to (−180, 180], counter-clockwise seen from above positive — and absolute
(what ``heading_mae`` averages).

Its growth over a stream is measured two ways on the absolute error (:class:`HeadingDrift`):

- the least-squares slope of |heading error| against time, in degrees per minute;
- the mean |heading error| over the last ``window`` seconds minus that over the first
  ``window`` seconds (default 10 s; half the stream when it is shorter than two windows), in
  degrees, and the same divided by the time between the two windows' mean times, per minute
  (for a straight ramp both rates are the slope).

Pure functions; the report and ``evo evaluate`` call them on every scenario's estimate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.arm.kinematics import end_points
from evo.fitness.aligned import heading_angles

#: Seconds at each end of a stream whose mean |heading error| is compared.
DRIFT_WINDOW_S = 10.0


@dataclass(frozen=True, eq=False)
class HeadingError:
    """Per-frame heading error of one estimate.

    Attributes:
        t: frame times (N,), s.
        signed: estimate's heading minus the truth's (N,), degrees in (−180, 180].
    """

    t: np.ndarray
    signed: np.ndarray

    @property
    def absolute(self) -> np.ndarray:
        """|signed| (N,), degrees in [0, 180]: the per-frame value ``heading_mae`` averages."""
        return np.abs(self.signed)


@dataclass(frozen=True)
class HeadingDrift:
    """How fast the |heading error| of a stream grows.

    Attributes:
        slope_per_min: least-squares slope of |heading error| against time, degrees per minute.
        late_minus_early: mean |heading error| over the last window minus over the first, degrees.
        late_minus_early_per_min: that difference over the time between the windows' mean frame
            times, degrees per minute (NaN when the windows have the same mean time).
        window_s: the window used, s.
        mean: the mean |heading error| of the stream, degrees.
        duration_s: last frame time minus first, s.
    """

    slope_per_min: float
    late_minus_early: float
    late_minus_early_per_min: float
    window_s: float
    mean: float
    duration_s: float


def signed_heading_from_ends(true_ends: np.ndarray, est_ends: np.ndarray) -> np.ndarray:
    """Per frame, the estimate's heading minus the truth's (degrees, (−180, 180]) from
    end points (N, K, 3): minus the turn that best maps the estimate onto the truth."""
    theta = heading_angles(true_ends, est_ends)  # rotates the estimate onto the truth
    deg = -np.degrees(theta)
    return np.where(deg <= -180.0, deg + 360.0, deg)  # atan2 gives [−π, π]; −180 is +180


def heading_error(t: np.ndarray, true_angles: np.ndarray, est_angles: np.ndarray,
                  geometry: ArmGeometry) -> HeadingError:
    """The per-frame heading error of an estimate (N, 7) against the true angles (N, 7)."""
    t = np.asarray(t, dtype=float)
    signed = signed_heading_from_ends(end_points(true_angles, geometry), end_points(est_angles, geometry))
    if signed.shape != t.shape:
        raise ValueError(f"{len(t)} frame times for {len(signed)} frames")
    return HeadingError(t=t, signed=signed)


def least_squares_slope(t: np.ndarray, y: np.ndarray) -> float:
    """The slope of the least-squares line through (t, y), per unit of t (NaN for < 2 distinct times)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    dt = t - t.mean()
    den = float(dt @ dt)
    return float(dt @ (y - y.mean()) / den) if den > 0 else float("nan")


def running_mean(t: np.ndarray, y: np.ndarray, window_s: float) -> np.ndarray:
    """The centred mean of ``y`` over ``window_s`` seconds around each frame (fewer frames at the
    ends), for the drift figure's trend lines; frames are taken as evenly spaced."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if len(t) < 2:
        return y.copy()
    dt = (t[-1] - t[0]) / (len(t) - 1)
    k = max(1, int(round(window_s / dt)) if dt > 0 else 1) | 1  # odd, so the window is centred
    k = min(k, len(y) - (1 - len(y) % 2))  # no longer than the stream ("same" would return the kernel's length)
    kernel = np.ones(k)
    return np.convolve(y, kernel, "same") / np.convolve(np.ones(len(y)), kernel, "same")


def heading_drift(err: HeadingError, window_s: float = DRIFT_WINDOW_S) -> HeadingDrift:
    """The growth of |heading error| over a stream (see the module docstring)."""
    if window_s <= 0:
        raise ValueError(f"the drift window must be positive, got {window_s}")
    t, a = err.t, err.absolute
    if len(t) < 2:
        raise ValueError("heading drift needs at least two frames")
    span = float(t[-1] - t[0])
    w = min(window_s, span / 2)
    early, late = t <= t[0] + w, t >= t[-1] - w
    change = float(a[late].mean() - a[early].mean())
    gap = float(t[late].mean() - t[early].mean())
    return HeadingDrift(
        slope_per_min=60.0 * least_squares_slope(t, a),
        late_minus_early=change,
        late_minus_early_per_min=60.0 * change / gap if gap > 0 else float("nan"),
        window_s=w, mean=float(a.mean()), duration_s=span,
    )


def mean_drift(drifts: Sequence[HeadingDrift]) -> dict[str, float]:
    """The scenarios' drift figures averaged with equal weight per scenario, as the table's columns:
    ``heading_drift_per_min`` (slope), ``heading_late_minus_early`` (deg) and its per-minute rate."""
    if not drifts:
        raise ValueError("no scenarios to average the heading drift over")
    return {
        "heading_drift_per_min": float(np.mean([d.slope_per_min for d in drifts])),
        "heading_late_minus_early": float(np.mean([d.late_minus_early for d in drifts])),
        "heading_late_minus_early_per_min": float(np.mean([d.late_minus_early_per_min for d in drifts])),
    }


#: The columns :func:`mean_drift` adds to a comparison's table, in order.
DRIFT_COLUMNS: tuple[str, ...] = ("heading_drift_per_min", "heading_late_minus_early",
                                  "heading_late_minus_early_per_min")
