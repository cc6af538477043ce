"""Named scenario sets: what configurations are trained and judged on (thesis: "Finding
optimal algorithm settings", "Experimental results"; SPEC §4, §6).

Training and held-out sets are disjoint by construction: their seeds come from disjoint
ranges, and the held-out set adds variants the training set never has (other noise,
misplaced mounts, other arm sizes). "sweep" holds fixed-T scenarios for error-against-
movement-time curves (thesis Appendix A). "mocap" holds one scenario per arm of every
real motion-capture clip (.bvh) in a folder, by default the clips shipped in
``evo/data/mocap``; it is built by :mod:`evo.mocap.sets` (a plugin set, :data:`PLUGIN_SETS`)
and its regime, count and duration do not apply.

Any set name with the suffix ``+gyro`` (``train+gyro``, ``heldout+gyro``, ``mocap+gyro``)
is the same set with a MotionPlus on every unit and a calibration lead-in (issue 13): the
same motions after the lead-in, the same noise seeds, gyro blocks drawn from their own
stream, and names ending in ``+gyro``.
"""

from __future__ import annotations

import importlib
from dataclasses import replace
from typing import Any, Callable

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.errors import ScenarioError
from evo.fitness.scenario import REGIMES, GyroSpec, NoiseSpec, ScenarioSpec

#: Seed ranges: train [10_000, 20_000) (train-noisy: 500 above each regime's train seeds), held-out [90_000, 100_000), sweep [50_000, 60_000),
#: mocap [70_000, 80_000) (70_000 + 2 · clip index + arm index, left 0 / right 1; the mocap
#: seeds drive sensor noise and timing only, the motion is the clip's).
TRAIN_SEED, HELDOUT_SEED, SWEEP_SEED, MOCAP_SEED = 10_000, 90_000, 50_000, 70_000
#: The noise a training scenario has: 8-bit counts and the idle jitter the thesis saw.
TRAIN_NOISE = NoiseSpec(quantise=True, idle_noise=0.7)
#: Held-out noise: stronger idle noise, unit zero offsets and misplaced mounts.
HELDOUT_NOISE = NoiseSpec(quantise=True, idle_noise=1.0, zero_offset=2.0, mount_shift=0.01, mount_tilt=0.03)
SWEEP_TIMES: tuple[float, ...] = (0.25, 0.375, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0)

#: "train-noisy": training seeds with the held-out set's noise *model* (other draws, the
#: nominal arm): for configurations that must survive misplaced mounts and unit offsets.
TRAIN_NOISY_NOISE = HELDOUT_NOISE

#: Gyro noise of the "+gyro" sets (deg/s; docs/model.md "Gyros" gives the sources): the
#: training sets' and the held-out sets' (a larger bias, more noise, a faster drift).
TRAIN_GYRO = GyroSpec(quantise=True, zero_offset=1.0, noise=0.3, drift=0.02)
HELDOUT_GYRO = GyroSpec(quantise=True, zero_offset=2.0, noise=0.5, drift=0.05)
#: Seconds of calibration pose at the start of every "+gyro" scenario.
GYRO_CALIBRATION = 1.0
GYRO_SUFFIX = "+gyro"

#: Sets made by other scenario sources, by the module that registers each (imported on first
#: use, so this module depends on no source package: they depend on the simulator).
PLUGIN_SETS: dict[str, str] = {"mocap": "evo.mocap.sets", "train-live": "evo.live.sets", "logs": "evo.live.sets"}
SETS: tuple[str, ...] = ("train", "train-noisy", "heldout", "sweep", *PLUGIN_SETS)
#: name -> builder(regime=, count=, duration=, dt=, folder=) of the plugin sets.
SET_BUILDERS: dict[str, Callable[..., list[Any]]] = {}


def register_set(name: str, builder: Callable[..., list[Any]]) -> None:
    """Register the builder of a plugin set (called by the module named in :data:`PLUGIN_SETS`)."""
    SET_BUILDERS[name] = builder


def split_set(name: str) -> tuple[str, bool]:
    """A set name's base set and whether it carries gyros: ``heldout+gyro`` -> (heldout, True)."""
    if name.endswith(GYRO_SUFFIX):
        return name[: -len(GYRO_SUFFIX)], True
    return name, False


def known_set(name: str) -> bool:
    base, gyro = split_set(name)
    return base in SETS and not (gyro and base in ("logs", "train-live"))


def check_set(name: str) -> None:
    """One error for a set name :func:`scenario_set` does not know."""
    if not known_set(name):
        raise ScenarioError(f"unknown scenario set {name!r}; known: {', '.join(SETS)} "
                            f"(each also as <set>{GYRO_SUFFIX}, but for logs and train-live)")


def with_gyro(spec: Any, gyro: GyroSpec, calibration: float = GYRO_CALIBRATION) -> Any:
    """A spec with a MotionPlus on each unit and a calibration lead-in, named ``<label>+gyro``."""
    return replace(spec, gyro=gyro, calibration=calibration, name=f"{spec.label}{GYRO_SUFFIX}")


def regime_index(regime: str) -> int:
    if regime not in REGIMES:
        raise ScenarioError(f"unknown regime {regime!r}; known: {', '.join(REGIMES)}")
    return list(REGIMES).index(regime)


def scenario_set(name: str, regime: str = "all", count: int = 3, duration: float = 60.0,
                 dt: float = 0.03, folder: str | None = None) -> list[Any]:
    """The specs of a named set for one regime.

    Args:
        name: "train", "train-noisy", "heldout", "sweep" or "mocap" (sweep and mocap ignore ``regime``;
            mocap also ``count`` and ``duration``: every clip is used whole).
        regime: a name in :data:`REGIMES`.
        count: scenarios per regime (train, train-noisy), or per variant (held-out), or per T (sweep).
        duration: seconds per scenario.
        dt: frame interval.
        folder: mocap: the folder of .bvh clips (default: the shipped clips); logs: the folder
            of registered sessions (required).
    """
    base, gyro = split_set(name)
    if gyro:
        if base in ("logs", "train-live"):
            raise ScenarioError(f"scenario set {name!r}: live sessions carry gyros when they were "
                                f"recorded with a MotionPlus; use {base!r}")
        noise = TRAIN_GYRO if base in ("train", "sweep") else HELDOUT_GYRO
        return [with_gyro(s, noise) for s in scenario_set(base, regime, count, duration, dt, folder)]
    if name in PLUGIN_SETS:
        builder = SET_BUILDERS.get(name)
        if builder is None:
            importlib.import_module(PLUGIN_SETS[name])  # registers the set
            builder = SET_BUILDERS[name]
        return builder(regime=regime, count=count, duration=duration, dt=dt, folder=folder)
    if count < 1:
        raise ScenarioError(f"count must be at least 1, got {count}")
    if name == "train":
        base = TRAIN_SEED + 1000 * regime_index(regime)
        return [ScenarioSpec(seed=base + i, regime=regime, duration=duration, dt=dt, noise=TRAIN_NOISE,
                             name=f"train-{regime}-{i}") for i in range(count)]
    if name == "train-noisy":
        base = TRAIN_SEED + 1000 * regime_index(regime) + 500
        return [ScenarioSpec(seed=base + i, regime=regime, duration=duration, dt=dt, jitter=0.1,
                             noise=TRAIN_NOISY_NOISE, name=f"train-noisy-{regime}-{i}") for i in range(count)]
    if name == "heldout":
        base = HELDOUT_SEED + 1000 * regime_index(regime)
        geometries = {
            "nominal": DEFAULT_GEOMETRY,
            "long": DEFAULT_GEOMETRY.scaled(0.34, 0.30),
            "short": DEFAULT_GEOMETRY.scaled(0.26, 0.24),
        }
        specs = []
        for j, (gname, geom) in enumerate(geometries.items()):
            for i in range(count):
                specs.append(ScenarioSpec(seed=base + 100 * j + i, regime=regime, duration=duration, dt=dt,
                                          jitter=0.1, noise=HELDOUT_NOISE, geometry=geom,
                                          name=f"heldout-{regime}-{gname}-{i}"))
        return specs
    if name == "sweep":
        return [ScenarioSpec(seed=SWEEP_SEED + 100 * j + i, movement_time=T, duration=duration, dt=dt,
                             noise=TRAIN_NOISE, name=f"sweep-T{T:g}-{i}")
                for j, T in enumerate(SWEEP_TIMES) for i in range(count)]
    raise ScenarioError(f"unknown scenario set {name!r}; known: {', '.join(SETS)}")


def with_geometry_side(specs: list[ScenarioSpec], side: str) -> list[ScenarioSpec]:
    """The same specs on a right (or left) arm."""
    return [replace(s, geometry=replace(s.geometry, side=side)) for s in specs]
