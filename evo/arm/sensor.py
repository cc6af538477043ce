"""Sensor model: readings from motion and WiiMote 8-bit counts (thesis: "Acceleration
calculations", "Reproducing WiiMote readings"; SPEC §3).

    s_n = O_n^T (g + a_n),  g = (0, 0, 9.81)          (at rest: +1 g "up")
    counts = clip(trunc(128.5 + 32 s / 9.81), 0, 255)  (128 is 0 g, 32 counts per g)
"""

from __future__ import annotations

import numpy as np

G = 9.81
GRAVITY = np.array([0.0, 0.0, G])
ZERO_COUNT = 128.0
COUNTS_PER_G = 32.0


def readings_from_motion(frames: np.ndarray, accelerations: np.ndarray) -> np.ndarray:
    """Readings (N, 3, 3) in m/s² of sensors with frames (N, 3, 3, 3) and world accelerations (N, 3, 3)."""
    return np.einsum("nkij,nki->nkj", frames, accelerations + GRAVITY)


def counts_float(readings: np.ndarray) -> np.ndarray:
    """Readings as un-rounded counts (128 + 32 s/g), the scale on which count noise is added."""
    return ZERO_COUNT + COUNTS_PER_G * np.asarray(readings) / G


def quantise(readings: np.ndarray, offset_counts: np.ndarray | float = 0.0) -> np.ndarray:
    """WiiMote counts (uint8) of readings in m/s², with any noise already added on the count scale."""
    raw = np.trunc(counts_float(readings) + 0.5 + offset_counts)
    return np.clip(raw, 0, 255).astype(np.uint8)


def dequantise(counts: np.ndarray) -> np.ndarray:
    """Readings in m/s² from counts: (c - 128) / 32 · 9.81 (SPEC §5)."""
    return (np.asarray(counts, dtype=float) - ZERO_COUNT) / COUNTS_PER_G * G
