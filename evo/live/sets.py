"""The live scenario sets (SPEC §7; docs/live.md "Logs as a scenario set"): "logs", the
registered sessions of a folder, and "train-live", training motions seen through simulated
live units (100 Hz, 10-bit counts, their own clocks and calibrations, tick resampling).
Registered with :func:`evo.fitness.scenarios.register_set`; train-live seeds are 700 above
each regime's training seeds."""

from __future__ import annotations

from typing import Any

from evo.fitness.scenarios import TRAIN_SEED, regime_index, register_set
from evo.live.logs import log_set, train_live_set


def logs(regime: str = "all", count: int = 3, duration: float = 60.0, dt: float = 0.03,
         folder: str | None = None) -> list[Any]:
    """Every registered session of ``folder``; regime, count and duration do not apply."""
    return log_set(folder)


def train_live(regime: str = "all", count: int = 3, duration: float = 60.0, dt: float = 0.03,
               folder: str | None = None) -> list[Any]:
    return train_live_set(regime, count, duration, dt, TRAIN_SEED + 1000 * regime_index(regime) + 700)


register_set("logs", logs)
register_set("train-live", train_live)
