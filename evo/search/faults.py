"""Fault injection for tests of run folders (docs/reliability.md): a process started with
``EVO_KILL_AT=<point>:<generation>`` kills itself with SIGKILL at that write point of that
generation, as a power cut or ``kill -9`` would. Points: ``after-evaluations.csv``,
``after-history.csv``, ``after-hall``, ``after-checkpoint`` (:data:`POINTS`, every run), and
``after-validation`` (a validation point of a ``--validation`` run). Unset (always, outside
tests), it does nothing.
"""

from __future__ import annotations

import os
import signal

POINTS: tuple[str, ...] = ("after-evaluations.csv", "after-history.csv", "after-hall", "after-checkpoint")


def kill_point(point: str, generation: int) -> None:
    """SIGKILL this process if ``EVO_KILL_AT`` names this point and generation."""
    want = os.environ.get("EVO_KILL_AT")
    if want and want == f"{point}:{generation}":
        os.kill(os.getpid(), signal.SIGKILL)
