"""The "mocap" scenario set: one scenario per arm of every clip in a folder (SPEC §4, §7;
docs/mocap.md). Registered with :func:`evo.fitness.scenarios.register_set`; its seeds come
from the range :data:`~evo.fitness.scenarios.MOCAP_SEED` (70_000 + 2 · clip index + arm index)
and drive sensor noise and timing only: the motion is the clip's."""

from __future__ import annotations

from typing import Any

from evo.fitness.scenarios import MOCAP_SEED, TRAIN_NOISE, register_set
from evo.mocap.scenario import MocapSpec, shipped_clips


def mocap_set(regime: str = "all", count: int = 3, duration: float = 60.0, dt: float = 0.03,
              folder: str | None = None) -> list[Any]:
    """Every clip arm of ``folder`` (default: the shipped clips); regime, count and duration do not apply."""
    return [MocapSpec(clip=str(path), arm=arm, dt=dt, seed=MOCAP_SEED + 2 * i + j, noise=TRAIN_NOISE,
                      name=f"mocap-{path.stem}-{arm}")
            for i, path in enumerate(shipped_clips(folder)) for j, arm in enumerate(("left", "right"))]


register_set("mocap", mocap_set)
