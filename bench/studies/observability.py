"""What the readings can tell, measured without any estimator (docs/model.md "What
accelerometers can observe"; issue 11's targets).

    python bench/studies/observability.py --sets heldout/slow,mocap --step 10 --starts 30

Two measurements per set, each on every ``step``-th frame:

* **Static twins.** Poses inside the joint limits whose three gravity directions
  ``O_nᵀ g`` equal the true pose's (residual < 1e-5 m/s²), found by a bounded least-squares
  solve from ``starts`` random poses. Per frame: the largest heading-aligned end-point
  distance from the truth among them. A twin far from the truth is a pose slow motion can
  tell apart only through the (small) dynamic part of the readings.
* **Noise floor of an oracle.** Per frame, the static solution of the noisy readings minus
  their *true* dynamic part, solved from the *true* pose: an estimator that knew the motion's
  accelerations and the right branch exactly, and used one frame at a time. What is left is
  the error the sensor noise alone makes; the constant parts (unit zero offsets, mount tilts)
  no averaging over frames removes. Printed per noise source alone and for the set's own
  noise model.

Nothing is asserted: read the numbers. The estimators' figures for the same sets come from
``evo compare`` / ``bench/studies/kalman_eval.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

from evo.arm.kinematics import sensor_readings
from evo.arm.sensor import COUNTS_PER_G, G
from evo.fitness.aligned import aligned_frame_errors
from evo.fitness.scenario import NoiseSpec
from evo.fitness.scenarios import HELDOUT_NOISE, scenario_set

COUNTS_PER_MS2 = COUNTS_PER_G / G  # the WiiMote's scale
TWIN_RESIDUAL = 1e-5  # m/s²: a solve that lands this close reproduces the gravity directions
_Z = np.zeros((1, 7))


def gravity(angles: np.ndarray, geometry) -> np.ndarray:
    """The static readings ``O_nᵀ g`` of poses (N, 7), shape (N, 3, 3)."""
    z = np.zeros_like(angles)
    return sensor_readings(angles, z, z, geometry)


def static_solve(target: np.ndarray, start: np.ndarray, geometry, bounds=None):
    """Least squares of the static readings of one pose against ``target`` (9,)."""
    def residual(x: np.ndarray) -> np.ndarray:
        return sensor_readings(x[None], _Z, _Z, geometry)[0].ravel() - target

    kw = {} if bounds is None else {"bounds": bounds}
    return least_squares(residual, start, xtol=1e-12, ftol=1e-12, gtol=1e-12, **kw)


def static_twins(pose: np.ndarray, geometry, starts: int, rng: np.random.Generator) -> np.ndarray:
    """Poses inside the limits with the gravity directions of ``pose`` (7,), from random starts,
    shape (K, 7); the truth itself is usually among them."""
    lo, hi = np.array(geometry.limits.lower), np.array(geometry.limits.upper)
    target = gravity(pose[None], geometry)[0].ravel()
    solves = (static_solve(target, x0, geometry, (lo, hi)) for x0 in lo + (hi - lo) * rng.random((starts, 7)))
    return np.array([r.x for r in solves if np.linalg.norm(r.fun) < TWIN_RESIDUAL]).reshape(-1, 7)


def twin_distances(angles: np.ndarray, geometry, starts: int, rng: np.random.Generator) -> np.ndarray:
    """Per pose, the largest aligned end-point distance of a static twin inside the limits."""
    out = np.zeros(len(angles))
    for k, a in enumerate(angles):
        twins = static_twins(a, geometry, starts, rng)
        if len(twins):
            d, _ = aligned_frame_errors(np.repeat(a[None], len(twins), 0), twins, geometry)
            out[k] = d.mean(axis=1).max()
    return out


def dynamic_counts(scenario) -> np.ndarray:
    """Per sensor, the mean size of the readings' dynamic part |O_nᵀ a_n| in counts (the part
    that tells twins apart)."""
    f, g = scenario.frames, scenario.geometry.nominal()
    dyn = sensor_readings(f.angles, f.rates, f.accels, g) - gravity(f.angles, g)
    return np.linalg.norm(dyn, axis=2).mean(axis=0) * COUNTS_PER_MS2


def oracle_errors(scenario, step: int) -> np.ndarray:
    """Per sampled frame, the aligned end-point error of the oracle static solve (see above)."""
    f, g = scenario.frames, scenario.geometry.nominal()
    idx = np.arange(0, len(f.t), step)
    a, da, dda = f.angles[idx], f.rates[idx], f.accels[idx]
    static = f.observed[idx] - (sensor_readings(a, da, dda, g) - gravity(a, g))
    est = np.array([static_solve(static[i].ravel(), a[i], g).x for i in range(len(idx))])
    d, _ = aligned_frame_errors(a, est, g)
    return d.mean(axis=1)


def noise_variants() -> dict[str, NoiseSpec | None]:
    """Each held-out noise source alone, then the set's own model (None: as the spec has it)."""
    return {
        "exact readings": NoiseSpec(quantise=False),
        "8-bit counts": NoiseSpec(),
        "idle noise 1 count (unrounded)": NoiseSpec(quantise=False, idle_noise=HELDOUT_NOISE.idle_noise),
        "zero offsets ±2 counts": NoiseSpec(quantise=False, zero_offset=HELDOUT_NOISE.zero_offset),
        "mount tilt 0.03 rad": NoiseSpec(quantise=False, mount_tilt=HELDOUT_NOISE.mount_tilt),
        "offsets + tilt": NoiseSpec(quantise=False, zero_offset=HELDOUT_NOISE.zero_offset,
                                    mount_tilt=HELDOUT_NOISE.mount_tilt),
        "the set's own noise model": None,
    }


def specs_of(where: str, count: int, duration: float) -> list:
    name, _, regime = where.partition("/")
    if name == "mocap":
        return scenario_set("mocap")
    return scenario_set(name, regime or "all", count=count, duration=duration)


def summary(d: np.ndarray) -> str:
    return (f"mean {d.mean():.4f} median {np.median(d):.4f} "
            f"(frames with a value > 0.05 m: {np.mean(d > 0.05):.2f}, > 0.1 m: {np.mean(d > 0.1):.2f})")


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sets", default="heldout/slow,mocap")
    p.add_argument("--count", type=int, default=1, help="scenarios per variant of a simulated set")
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--step", type=int, default=10, help="use every step-th frame")
    p.add_argument("--starts", type=int, default=30, help="random starts per frame for the twins")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    for where in args.sets.split(","):
        specs = specs_of(where, args.count, args.duration)
        rng = np.random.default_rng(args.seed)
        twins, dynamic, frames = [], [], 0
        for spec in specs:
            sc = spec.simulate()
            twins.append(twin_distances(sc.frames.angles[::args.step], sc.geometry.nominal(), args.starts, rng))
            dynamic.append(dynamic_counts(sc) * len(sc.frames.t))
            frames += len(sc.frames.t)
        print(f"{where}: {len(specs)} streams, every {args.step}th frame; its noise: {specs[0].noise}")
        print(f"  dynamic part of the readings, mean |O_n^T a_n| (counts; upper arm, forearm, hand): "
              f"{np.round(np.sum(dynamic, axis=0) / frames, 2)}")
        print(f"  static twin, largest aligned distance from the truth (m): {summary(np.concatenate(twins))}")
        for label, noise in noise_variants().items():
            d = np.concatenate([oracle_errors((dataclasses.replace(s, noise=noise) if noise else s).simulate(),
                                              args.step) for s in specs])
            print(f"  oracle floor, {label}: aligned end-point error (m) {summary(d)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
