"""Frames from a session at a fixed tick: latest sample per unit, true intervals, gaps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from evo.arm.sensor import G
from evo.live.errors import SessionError
from evo.live.frames import session_frames, tick_frames
from evo.live.protocol import Calibration
from evo.live.session import DeviceLog, Session

CAL = Calibration((500, 500, 500), (600, 600, 600))


def log(role, t, counts=None):
    t = np.asarray(t, dtype=float)
    c = np.tile([500, 500, 600], (len(t), 1)) if counts is None else counts
    return DeviceLog(role, f"v:{role}", "", "along", CAL, t, c)


def session(logs, side="left"):
    return Session(Path("x"), {"side": side}, {l.role: l for l in logs})


def test_latest_sample_and_true_times():
    t = [np.array([0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06]) + off for off in (0.0, 0.003, 0.006)]
    r = [np.arange(7)[:, None] * np.ones((1, 3)) + 10 * k for k in range(3)]
    frames, (lo, hi) = tick_frames(t, r, tick=0.03)
    assert lo == pytest.approx(0.006) and hi == pytest.approx(0.06)
    # ticks at 0.006, 0.036: each unit's latest sample at or before the tick
    assert frames.observed[:, 0, 0].tolist() == [0.0, 3.0]  # upper: samples at 0.0 and 0.03
    assert frames.observed[:, 2, 0].tolist() == [10 * 2 + 0.0, 20 + 3.0]
    assert frames.t[0] == pytest.approx(np.mean([0.0, 0.003, 0.006]))
    assert frames.t[1] == pytest.approx(np.mean([0.03, 0.033, 0.036]))


def test_counts_to_model_frame():
    s = session([log(r, np.arange(0, 1, 0.01)) for r in ("upper", "fore", "hand")])
    frames, gaps = session_frames(s, 0.03)
    # counts (500, 500, 600) = (0, 0, +1 g) in device axes -> (0, 0, +g) in the model frame
    assert np.allclose(frames.observed[0], [[0, 0, G]] * 3) and gaps == []
    assert len(frames) == 34  # ticks 0, 0.03, ..., 0.99


def test_gap_reported_with_times():
    t = np.arange(0, 2, 0.01)
    silent = np.concatenate([t[t < 0.8], t[t > 1.2]])
    s = session([log("upper", t), log("fore", silent), log("hand", t)])
    frames, gaps = session_frames(s, 0.03)
    assert len(gaps) == 1 and gaps[0].role == "fore"
    assert gaps[0].start == pytest.approx(0.79) and gaps[0].end == pytest.approx(1.21)
    assert "fore: no sample from 0.790 s to 1.210 s" in str(gaps[0])
    assert np.all(np.diff(frames.t) > 0)
    # a silence shorter than two ticks is not a gap
    short = np.concatenate([t[t < 0.8], t[t > 0.835]])  # 0.79 to 0.84: 50 ms < 2 ticks
    assert session_frames(session([log("upper", t), log("fore", short), log("hand", t)]), 0.03)[1] == []


def test_frames_need_all_three_units():
    with pytest.raises(SessionError, match="missing hand"):
        session_frames(session([log("upper", [0, 1]), log("fore", [0, 1])]), 0.03)
