"""The Wii MotionPlus gyroscope: rates to 14-bit counts and back (issue 13; docs/model.md
"Gyros").

Each axis reports a 14-bit count around a zero of 8192, in one of two ranges chosen per
axis and per report: a slow (fine) range while the rate fits in it, else a fast (coarse)
one, with a flag saying which. The constants are Dolphin's emulator
(``Source/Core/Core/HW/WiimoteEmu/MotionPlus.h``: ``ZERO_VALUE``, ``VALUE_SCALE`` = 0x4400 >> 2
counts at ``CALIBRATION_SLOW_SCALE_DEGREES`` = 270 deg/s or ``..._FAST_...`` = 1200 deg/s,
"values similar to that of a typical real M+"; its ``GetGyroscopeData`` picks the slow range
while |rate| < ``SLOW_MAX_RAD_PER_SEC``). The calibration block that carries a unit's own
zero and scale is wiibrew's "Wii Motion Plus" page (0xA60020, 32 bytes).

    slow = |w| < SLOW_MAX,   count = clip(round(8192 + w · scale(slow)), 1, 16383)

The range is kept symmetric (±8191 about the zero) so that a unit mounted with an axis
reversed maps counts exactly (``16384 - c``).
"""

from __future__ import annotations

import math

import numpy as np

ZERO_COUNT = 8192
MIN_COUNT, MAX_COUNT = 1, 16383
#: Counts per full scale and the full scales of the two ranges (deg/s).
VALUE_SCALE = 0x4400 >> 2
SLOW_DEGREES, FAST_DEGREES = 270.0, 1200.0
#: Counts per rad/s of the slow and fast ranges.
SLOW_SCALE = VALUE_SCALE / SLOW_DEGREES * 180.0 / math.pi
FAST_SCALE = VALUE_SCALE / FAST_DEGREES * 180.0 / math.pi
#: The largest rate (rad/s) the slow range reports; the fast range saturates at FAST_MAX.
SLOW_MAX = ZERO_COUNT / SLOW_SCALE
FAST_MAX = ZERO_COUNT / FAST_SCALE
#: A rate (rad/s) at or past this magnitude came from a count at the fast range's rail (within
#: half a count of 1 or 16383, about ±2259 deg/s): the true rate is at least that, not that.
FAST_RAIL = (MAX_COUNT - ZERO_COUNT - 0.5) / FAST_SCALE


def slow_mode(rate: np.ndarray) -> np.ndarray:
    """The per-axis slow-mode flag a MotionPlus reports for rates (rad/s)."""
    return np.abs(np.asarray(rate, dtype=float)) < SLOW_MAX


def counts_from_rate(rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """14-bit counts (uint16) and slow flags (bool) of rates in rad/s (any shape)."""
    w = np.asarray(rate, dtype=float)
    slow = slow_mode(w)
    raw = ZERO_COUNT + w * np.where(slow, SLOW_SCALE, FAST_SCALE)
    return np.clip(np.round(raw), MIN_COUNT, MAX_COUNT).astype(np.uint16), slow


def rate_from_counts(counts: np.ndarray, slow: np.ndarray) -> np.ndarray:
    """Rates in rad/s from counts and their slow flags (the nominal zero and scales)."""
    c = np.asarray(counts, dtype=float) - ZERO_COUNT
    return c / np.where(np.asarray(slow, dtype=bool), SLOW_SCALE, FAST_SCALE)


def check_counts(counts: np.ndarray) -> np.ndarray:
    """Indices of counts outside 0..16383 or not integers (empty when all are valid)."""
    c = np.asarray(counts, dtype=float)
    return np.argwhere((c < 0) | (c > 16383) | (c != np.round(c)) | ~np.isfinite(c))
