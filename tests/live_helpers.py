"""Helpers shared by the live tests (tests/ is on the path: conftest)."""

from __future__ import annotations

from evo.live.driver import Wiimote


def drain(w: Wiimote, until: float) -> list:
    """Every sample a (virtual) unit delivers until its clock reaches ``until``."""
    out, clock = [], w.device.clock
    while clock.now() < until:
        while (s := w.poll(0)) is not None or w.last_kind != "none":
            if s is not None:
                out.append(s)
        clock.sleep(0.001)
    return out
