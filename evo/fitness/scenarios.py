"""Named scenario sets: what configurations are trained and judged on (thesis: "Finding
optimal algorithm settings", "Experimental results"; SPEC §4, §6).

Training and held-out sets are disjoint by construction: their seeds come from disjoint
ranges, and the held-out set adds variants the training set never has (other noise,
misplaced mounts, other arm sizes). "validation" (issue 28 item 2) is drawn like the
training set (its noise, the nominal arm) from a third seed range: what a run's
``--validation`` re-scores the hall of fame on to pick what ``evo export`` takes;
:func:`shared_seeds` names the scenarios two sets share (a run refuses any). "sweep" holds fixed-T scenarios for error-against-
movement-time curves (thesis Appendix A). "mocap" holds one scenario per arm of every
real motion-capture clip (.bvh) in a folder, by default the clips shipped in
``evo/data/mocap``; it is built by :mod:`evo.mocap.sets` (a plugin set, :data:`PLUGIN_SETS`)
and its regime, count and duration do not apply.

Any set name with the suffix ``+gyro`` (``train+gyro``, ``heldout+gyro``, ``mocap+gyro``)
is the same set with a MotionPlus on every unit and a calibration lead-in (issue 13): the
same motions after the lead-in, the same noise seeds, gyro blocks drawn from their own
stream, and names ending in ``+gyro``.

Any set name may end in ``@FAULT`` (issue 24 item 3, docs/model.md "Real units"): the same set
with every unit carrying one of :data:`FAULTS`, a MotionPlus gain or sign error or an
accelerometer of 24-27 counts per g read right or read as the SPEC's 32
(``heldout+gyro@gyro-scale+20``, ``heldout@acc-25-nominal``); gyro faults need a ``+gyro`` set.
The motions, noise draws and seeds are the set's; scenario names end in ``@FAULT``.

"heldout-long" (issue 24 item 2, docs/model.md "Kalman with gyros") holds long held-out
streams: :data:`LONG_DURATION` seconds each (5 minutes of motion after the ``+gyro`` set's 1-s
calibration hold; ``duration`` does not apply), the held-out noise, one arm size per stream in
turn (nominal, long, short), seeds from their own range. ``heldout-long+gyro`` carries the
held-out gyro model (:data:`HELDOUT_GYRO`, whose bias walks): what shows whether a filter's
heading stays right for minutes, not seconds. It is meant for the slow and medium regimes; the
30-minute stream of the bench (bench/gyro_long.py) is :func:`long_spec` with another duration.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, replace
from typing import Any, Callable

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.errors import ScenarioError
from evo.fitness.scenario import REGIMES, GyroSpec, NoiseSpec, ScenarioSpec

#: Seed ranges: train [10_000, 20_000) (train-noisy: 500 above each regime's train seeds), held-out [90_000, 100_000), sweep [50_000, 60_000),
#: validation [30_000, 40_000) (1000 per regime, as train),
#: mocap [70_000, 80_000) (70_000 + 2 · clip index + arm index, left 0 / right 1; the mocap
#: seeds drive sensor noise and timing only, the motion is the clip's), heldout-long
#: [40_000, 41_000) (40_000 + 100 · regime index + i; the bench's 30-minute stream 40_900 + i).
TRAIN_SEED, HELDOUT_SEED, SWEEP_SEED, MOCAP_SEED = 10_000, 90_000, 50_000, 70_000
HELDOUT_LONG_SEED = 40_000
#: Seconds of a heldout-long stream: the 1-s calibration hold of its +gyro form, then 5 minutes.
LONG_DURATION = 301.0
#: The seed of the bench's 30-minute stream (bench/gyro_long.py): in heldout-long's range, above its regimes'.
BENCH_LONG_SEED = HELDOUT_LONG_SEED + 900
VALIDATION_SEED = 30_000
#: Fresh training draws (``evo evolve --refresh``): draw d >= 1 of a training scenario with
#: seed s takes seed REFRESH_SEED + REFRESH_STRIDE * (d - 1) + (s - TRAIN_SEED), above every
#: other range, so no draw shares a seed with another draw, a held-out or a validation set.
REFRESH_SEED, REFRESH_STRIDE = 1_000_000, 10_000
#: The sets whose scenarios a refresh can draw afresh (the others are fixed clips, sweeps or logs).
REFRESHABLE: tuple[str, ...] = ("train", "train-noisy")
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
FAULT_MARK = "@"


@dataclass(frozen=True)
class Fault:
    """A real unit's departure from the simulator's nominal one.

    Attributes:
        text: what it is, for people.
        gyro: a MotionPlus fault (needs a ``+gyro`` set), else an accelerometer one.
        scale: per unit and axis, the MotionPlus gain (gyro faults).
        sign: per unit and axis, +1 or -1 (gyro faults).
        counts_per_g: the accelerometer's counts per g (accelerometer faults).
        read_counts_per_g: what its readings are converted with (None: its own).
    """

    text: str
    gyro: bool = False
    scale: tuple[tuple[float, float, float], ...] = ((1.0, 1.0, 1.0),) * 3
    sign: tuple[tuple[int, int, int], ...] = ((1, 1, 1),) * 3
    counts_per_g: float = 32.0
    read_counts_per_g: float | None = None

    def apply(self, spec: Any, name: str) -> Any:
        """``spec`` with this fault on every unit, named ``<label>@<name>``."""
        label = f"{spec.label}{FAULT_MARK}{name}"
        if self.gyro:
            return replace(spec, gyro=replace(spec.gyro, scale=self.scale, sign=self.sign), name=label)
        noise = replace(spec.noise, counts_per_g=self.counts_per_g, read_counts_per_g=self.read_counts_per_g)
        return replace(spec, noise=noise, name=label)


def _flip(unit: int, axis: int) -> tuple[tuple[int, int, int], ...]:
    return tuple(tuple(-1 if (u, a) == (unit, axis) else 1 for a in range(3)) for u in range(3))


#: The named faults of real units (issue 24 item 3): MotionPlus gains ±20 % (every unit and
#: axis, or mixed), one axis of one unit reversed, and accelerometers of 24-27 counts per g
#: (real remotes; the SPEC's is 32), read with their own calibration or taken as nominal.
FAULTS: dict[str, Fault] = {
    **{f"gyro-scale{p:+d}": Fault(f"every MotionPlus reads {abs(p)} % {'high' if p > 0 else 'low'}", gyro=True,
                                  scale=((1 + p / 100,) * 3,) * 3) for p in (20, -20, 10, -10, 5, -5)},
    "gyro-scale-mixed": Fault("MotionPlus gains of 0.8-1.2 by unit and axis", gyro=True,
                              scale=((1.2, 0.8, 1.1), (0.85, 1.15, 0.9), (1.1, 1.2, 0.8))),
    "gyro-flip-upper-y": Fault("the upper unit's MotionPlus y axis reversed", gyro=True, sign=_flip(0, 1)),
    "gyro-flip-fore-x": Fault("the fore unit's MotionPlus x axis reversed", gyro=True, sign=_flip(1, 0)),
    "gyro-flip-hand-z": Fault("the hand unit's MotionPlus z axis reversed", gyro=True, sign=_flip(2, 2)),
    **{f"acc-{n}": Fault(f"accelerometers of {n} counts per g, read with their calibration", counts_per_g=float(n))
       for n in (24, 25, 26, 27)},
    **{f"acc-{n}-nominal": Fault(f"accelerometers of {n} counts per g read as the nominal 32",
                                 counts_per_g=float(n), read_counts_per_g=32.0) for n in (24, 27)},
}


def split_fault(name: str) -> tuple[str, str | None]:
    """A set name's set and fault: ``heldout+gyro@gyro-scale+20`` -> (heldout+gyro, gyro-scale+20)."""
    if FAULT_MARK in name:
        head, fault = name.split(FAULT_MARK, 1)
        return head, fault
    return name, None

#: Sets made by other scenario sources, by the module that registers each (imported on first
#: use, so this module depends on no source package: they depend on the simulator).
PLUGIN_SETS: dict[str, str] = {"mocap": "evo.mocap.sets", "train-live": "evo.live.sets", "logs": "evo.live.sets"}
SETS: tuple[str, ...] = ("train", "train-noisy", "heldout", "heldout-long", "sweep", "validation", *PLUGIN_SETS)
#: name -> builder(regime=, count=, duration=, dt=, folder=) of the plugin sets.
SET_BUILDERS: dict[str, Callable[..., list[Any]]] = {}


def register_set(name: str, builder: Callable[..., list[Any]]) -> None:
    """Register the builder of a plugin set (called by the module named in :data:`PLUGIN_SETS`)."""
    SET_BUILDERS[name] = builder


def split_set(name: str) -> tuple[str, bool]:
    """A set name's base set and whether it carries gyros: ``heldout+gyro`` -> (heldout, True)
    (a fault, ``@FAULT``, is left out)."""
    name = split_fault(name)[0]
    if name.endswith(GYRO_SUFFIX):
        return name[: -len(GYRO_SUFFIX)], True
    return name, False


def known_set(name: str) -> bool:
    base, gyro = split_set(name)
    fault = split_fault(name)[1]
    if fault is not None and (fault not in FAULTS or (FAULTS[fault].gyro and not gyro) or base == "logs"):
        return False
    return base in SETS and not (gyro and base in ("logs", "train-live"))


def check_set(name: str) -> None:
    """One error for a set name :func:`scenario_set` does not know."""
    head, fault = split_fault(name)
    if fault is not None and known_set(head):
        if fault not in FAULTS:
            raise ScenarioError(f"scenario set {name!r}: unknown fault {fault!r}; known: {', '.join(FAULTS)}")
        if split_set(head)[0] == "logs":
            raise ScenarioError(f"scenario set {name!r}: recorded sessions carry their units' own faults")
        if FAULTS[fault].gyro and not split_set(head)[1]:
            raise ScenarioError(f"scenario set {name!r}: {fault} is a MotionPlus fault; use {split_set(head)[0]}"
                                f"{GYRO_SUFFIX}{FAULT_MARK}{fault}")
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
        name: "train", "train-noisy", "heldout", "heldout-long", "sweep" or "mocap" (sweep and mocap
            ignore ``regime``; mocap also ``count`` and ``duration``: every clip is used whole;
            heldout-long ``duration``: its streams are :data:`LONG_DURATION` long).
        regime: a name in :data:`REGIMES`.
        count: scenarios per regime (train, train-noisy), or per variant (held-out), or per T (sweep).
        duration: seconds per scenario.
        dt: frame interval.
        folder: mocap: the folder of .bvh clips (default: the shipped clips); logs: the folder
            of registered sessions (required).
    """
    head, fault = split_fault(name)
    if fault is not None:
        check_set(name)
        return [FAULTS[fault].apply(s, fault) for s in scenario_set(head, regime, count, duration, dt, folder)]
    base, gyro = split_set(name)
    if gyro:
        if base in ("logs", "train-live"):
            raise ScenarioError(f"scenario set {name!r}: live sessions carry gyros when they were "
                                f"recorded with a MotionPlus; use {base!r}")
        noise = TRAIN_GYRO if base in ("train", "sweep", "validation") else HELDOUT_GYRO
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
    if name == "validation":
        base = VALIDATION_SEED + 1000 * regime_index(regime)
        return [ScenarioSpec(seed=base + i, regime=regime, duration=duration, dt=dt, noise=TRAIN_NOISE,
                             name=f"validation-{regime}-{i}") for i in range(count)]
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
    if name == "heldout-long":
        if count > 100:  # 100 seeds a regime: more would take the next regime's
            raise ScenarioError(f"heldout-long holds at most 100 streams per regime, got count {count}")
        return [long_spec(HELDOUT_LONG_SEED + 100 * regime_index(regime) + i, regime, LONG_DURATION, dt, i,
                          f"heldout-long-{regime}-{i}") for i in range(count)]
    if name == "sweep":
        return [ScenarioSpec(seed=SWEEP_SEED + 100 * j + i, movement_time=T, duration=duration, dt=dt,
                             noise=TRAIN_NOISE, name=f"sweep-T{T:g}-{i}")
                for j, T in enumerate(SWEEP_TIMES) for i in range(count)]
    raise ScenarioError(f"unknown scenario set {name!r}; known: {', '.join(SETS)}")


#: The arm sizes of the held-out sets, by name (heldout-long takes them in turn).
HELDOUT_GEOMETRIES = ("nominal", "long", "short")


def heldout_geometry(name: str):
    """A held-out arm size: the nominal arm, or one scaled longer or shorter."""
    return {"nominal": DEFAULT_GEOMETRY, "long": DEFAULT_GEOMETRY.scaled(0.34, 0.30),
            "short": DEFAULT_GEOMETRY.scaled(0.26, 0.24)}[name]


def long_spec(seed: int, regime: str, duration: float, dt: float, index: int, name: str) -> ScenarioSpec:
    """A long held-out stream (heldout-long, the bench's 30 minutes): the held-out noise and
    jitter, the ``index``-th arm size of :data:`HELDOUT_GEOMETRIES` in turn."""
    geometry = heldout_geometry(HELDOUT_GEOMETRIES[index % len(HELDOUT_GEOMETRIES)])
    return ScenarioSpec(seed=seed, regime=regime, duration=duration, dt=dt, jitter=0.1, noise=HELDOUT_NOISE,
                        geometry=geometry, name=name)


def redrawn(specs: list[ScenarioSpec], draw: int) -> list[ScenarioSpec]:
    """Draw ``draw`` of a training set (``evo evolve --refresh``): the same specs (regime,
    duration, noise, gyros) with fresh seeds (:data:`REFRESH_SEED`) and names ending in
    ``~<draw>``; draw 0 is the set itself."""
    if draw == 0:
        return list(specs)
    if draw < 0:
        raise ScenarioError(f"a training draw is 0 or more, got {draw}")
    out = []
    for s in specs:
        offset = s.seed - TRAIN_SEED
        if not 0 <= offset < REFRESH_STRIDE:
            raise ScenarioError(f"scenario {s.label!r} (seed {s.seed}) is not of a training set; only "
                                f"{' and '.join(REFRESHABLE)} are drawn afresh")
        out.append(replace(s, seed=REFRESH_SEED + REFRESH_STRIDE * (draw - 1) + offset, name=f"{s.label}~{draw}"))
    return out


def shared_seeds(a: list[Any], b: list[Any]) -> list[tuple[str, str]]:
    """(label in ``a``, label in ``b``) of every pair of scenarios with the same seed (the
    same random streams, so correlated draws), in ``a``'s order; empty for disjoint sets."""
    by: dict[int, str] = {}
    for s in b:
        if getattr(s, "seed", None) is not None:   # a recorded session has no seed
            by.setdefault(s.seed, s.label)
    return [(s.label, by[s.seed]) for s in a if getattr(s, "seed", None) in by]


def with_geometry_side(specs: list[ScenarioSpec], side: str) -> list[ScenarioSpec]:
    """The same specs on a right (or left) arm."""
    return [replace(s, geometry=replace(s.geometry, side=side)) for s in specs]
