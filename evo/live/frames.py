"""Estimator frames from a session at a fixed tick (SPEC §7: "frames are built at a fixed
tick from each device's latest sample"; issue 8 item 4).

The three units report independently at about 100 Hz. At every tick (default 30 ms, the
thesis's interval) the frame takes each unit's latest sample at or before the tick (what a
live estimator has at that moment: causal, no interpolation). The frame's time is the
mean receive time of the three samples it holds, so the intervals the estimator's dynamic
term sees are the true ones, not the nominal tick; a tick that brings no new sample from
any unit adds no frame. A unit silent for more than two ticks is a **gap**: reported with
its times (its last sample is held in the frames meanwhile, and the report says so).

Counts become m/s² through each unit's own calibration, (c − zero)/(one_g − zero) · g, and
then the axis map of its role and mount (:mod:`evo.live.axes`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evo.arm.sensor import G
from evo.fitness.frames import Frames
from evo.live.axes import ROLES, to_model
from evo.live.errors import SessionError
from evo.live.session import DeviceLog, Session

DEFAULT_TICK = 0.03


@dataclass(frozen=True)
class Gap:
    """A unit silent from ``start`` to ``end`` (its two samples around the silence), in seconds."""

    role: str
    start: float
    end: float

    def __str__(self) -> str:
        return f"{self.role}: no sample from {self.start:.3f} s to {self.end:.3f} s ({self.end - self.start:.3f} s)"


def device_readings(log: DeviceLog, side: str) -> np.ndarray:
    """A unit's samples (N, 3) in m/s² in the model's sensor frame."""
    return to_model(log.calibration.to_g(log.counts) * G, side, log.mount)


def find_gaps(role: str, t: np.ndarray, limit: float, lo: float, hi: float) -> list[Gap]:
    steps = np.diff(t)
    idx = np.flatnonzero(steps > limit)
    return [Gap(role, float(t[i]), float(t[i + 1])) for i in idx if t[i + 1] >= lo and t[i] <= hi]


def tick_frames(times: list[np.ndarray], readings: list[np.ndarray], tick: float = DEFAULT_TICK,
                span: tuple[float, float] | None = None) -> tuple[Frames, tuple[float, float]]:
    """Frames at ticks over the span every unit covers (optionally inside ``span``)."""
    lo = max(float(t[0]) for t in times)
    hi = min(float(t[-1]) for t in times)
    if span is not None:
        lo, hi = max(lo, span[0]), min(hi, span[1])
    if hi - lo < tick:
        raise SessionError(f"the units overlap for {max(hi - lo, 0.0):.3f} s, less than one tick ({tick:g} s)")
    ticks = lo + tick * np.arange(int(np.floor((hi - lo) / tick + 1e-9)) + 1)
    idx = [np.searchsorted(t, ticks, side="right") - 1 for t in times]
    sample_t = np.stack([t[i] for t, i in zip(times, idx)], axis=1)
    ft = sample_t.mean(axis=1)
    keep = np.concatenate([[True], np.diff(ft) > 1e-9])
    if span is not None:
        keep &= ft >= span[0]  # inside the span (the truth's): a frame's samples precede its tick
    # a frame's time must exceed every earlier one: the mean never decreases, so diff > 0 suffices
    observed = np.stack([r[i] for r, i in zip(readings, idx)], axis=1)[keep]
    return Frames(t=ft[keep], observed=observed), (lo, hi)


def session_frames(session: Session, tick: float = DEFAULT_TICK,
                   time_maps: dict[str, tuple[float, float]] | None = None,
                   span: tuple[float, float] | None = None) -> tuple[Frames, list[Gap]]:
    """Frames of a session and its gaps.

    Args:
        session: a session with an upper, fore and hand unit.
        tick: frame interval in seconds.
        time_maps: per role (a, b): the unit's times become a + b·t (registration, drift).
        span: only ticks inside (start, end), in the mapped times.
    """
    missing = [r for r in ROLES if r not in session.devices]
    if missing:
        raise SessionError(f"{session.folder}: frames need units upper, fore and hand; missing {', '.join(missing)}")
    if not (np.isfinite(tick) and 0.001 <= tick <= 1.0):
        raise SessionError(f"tick must be between 0.001 and 1 s, got {tick}")
    times, readings = [], []
    for r in ROLES:
        log = session.devices[r]
        a, b = (time_maps or {}).get(r, (0.0, 1.0))
        times.append(a + b * log.t)
        readings.append(device_readings(log, session.side))
    try:
        frames, (lo, hi) = tick_frames(times, readings, tick, span)
    except SessionError as exc:
        raise SessionError(f"{session.folder}: {exc}") from None
    gaps = [g for r, t in zip(ROLES, times) for g in find_gaps(r, t, 2 * tick, lo, hi)]
    return frames, sorted(gaps, key=lambda g: g.start)
