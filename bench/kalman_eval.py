"""Score kalman configs and the climber's evolved configs, raw and heading-aligned, on the
named scenario sets (the measurements behind docs/model.md "Kalman family").

    python bench/kalman_eval.py --kalman runs/kalman/fast.toml --climber runs/fast/best_export.toml \
        --sets heldout/fast,mocap,sweep

Each line: set/regime, estimator, end-point MAE raw, aligned per frame and aligned by one
constant turn per stream, heading error (deg), covariance repairs. ``--exact``: the same
motions read without sensor noise; ``--per-stream``: each stream's figures too; ``--reseed
K``: the aligned MAE again with every seed moved by 1000 k, k = 1..K (how much of a figure is
the luck of one noise draw). Nothing is asserted: read the numbers.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Sequence

import numpy as np

from evo.estimator import Estimator, load_config
from evo.estimator.kalman import KalmanConfig, KalmanEstimator, load_kalman_config
from evo.fitness.aligned import AlignedSums, aligned_error_sums, constant_heading_mae
from evo.fitness.metrics import ErrorSums, QUANTITIES, error_sums
from evo.fitness.scenario import NoiseSpec, Scenario
from evo.fitness.scenarios import scenario_set


def scenarios_of(where: str, count: int | None = None, duration: float | None = None,
                 exact: bool = False, seed_offset: int = 0) -> list[Scenario]:
    """"heldout/fast", "train/slow", "mocap", ... simulated; with ``exact``, the same motions
    and arms sensed without any noise (exact readings, no rounding, no offsets or tilts); with
    ``seed_offset``, every spec's seed moved by it (mocap: the same clips with other sensor
    noise and frame times; a simulated set: other motions too)."""
    name, _, regime = where.partition("/")
    kw = {}
    if count is not None:
        kw["count"] = count
    if duration is not None:
        kw["duration"] = duration
    specs = scenario_set(name, regime or "all", **kw)
    if exact:
        specs = [replace(s, noise=NoiseSpec(quantise=False)) for s in specs]
    if seed_offset:
        specs = [replace(s, seed=s.seed + seed_offset) for s in specs]
    return [s.simulate() for s in specs]


def score(estimator_of, scenarios: Sequence[Scenario]) -> dict[str, float]:
    """Pooled raw and aligned end-point MAE, heading error and repairs of an estimator factory."""
    raw = ErrorSums(np.zeros(len(QUANTITIES)), np.zeros(len(QUANTITIES)), 0)
    al = AlignedSums.zero()
    repairs, const, frames = 0, 0.0, 0
    for sc in scenarios:
        est = estimator_of(sc.geometry)
        angles = est.run(sc.frames.t, sc.frames.observed, getattr(sc.frames, "gyro", None))  # gyro: None or rates
        raw = raw + error_sums(sc.frames.angles, angles, sc.geometry)
        al = al + aligned_error_sums(sc.frames.angles, angles, sc.geometry)
        repairs += getattr(est, "repairs", 0)
        const += constant_heading_mae(sc.frames.angles, angles, sc.geometry) * len(angles)
        frames += len(angles)
    return {"raw": raw.value("positions", "mae"), "aligned": al.value("aligned_positions", "mae"),
            "heading": al.value("heading", "mae"), "tip": raw.value("tip", "mae"),
            "aligned_tip": al.value("aligned_tip", "mae"), "constant": const / frames, "repairs": repairs}


def kalman(config: KalmanConfig):
    return lambda geometry: KalmanEstimator(config, geometry)


def climber(path: str):
    config = load_config(path)
    return lambda geometry: Estimator(config, geometry)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kalman", action="append", default=[], metavar="TOML")
    ap.add_argument("--climber", action="append", default=[], metavar="TOML")
    ap.add_argument("--sets", default="heldout/fast,heldout/medium,heldout/slow,mocap")
    ap.add_argument("--exact", action="store_true", help="the sets' motions with exact readings (no sensor noise)")
    ap.add_argument("--per-stream", action="store_true", help="also one line per stream (not for the sweep)")
    ap.add_argument("--reseed", type=int, default=0, metavar="K",
                    help="also the aligned MAE with every seed + 1000 k, k = 1..K, and its mean and sd (not for the sweep)")
    args = ap.parse_args()
    ests = {p: kalman(load_kalman_config(p)) for p in args.kalman}
    ests.update({p: climber(p) for p in args.climber})
    for where in args.sets.split(","):
        scs = scenarios_of(where, exact=args.exact)
        # --reseed: the set again with moved seeds, simulated once for every estimator
        reseeded = [scenarios_of(where, exact=args.exact, seed_offset=1000 * k) for k in range(1, args.reseed + 1)]
        if where == "sweep":  # one line per movement time
            for g in dict.fromkeys(sc.spec.group for sc in scs):
                part = [sc for sc in scs if sc.spec.group == g]
                for name, factory in ests.items():
                    r = score(factory, part)
                    print(f"sweep/{g:9s} {name:40s} raw {r['raw']:.4f}  aligned {r['aligned']:.4f}  "
                          f"heading {r['heading']:5.1f} deg", flush=True)
            continue
        for name, factory in ests.items():
            whole = score(factory, scs)
            print(f"{where:15s} {name:40s} raw {whole['raw']:.4f}  aligned {whole['aligned']:.4f}  "
                  f"one turn per stream {whole['constant']:.4f}  heading {whole['heading']:5.1f} deg  "
                  f"repairs {whole['repairs']}", flush=True)
            for sc in scs if args.per_stream else ():
                r = score(factory, [sc])
                print(f"  {sc.spec.name:52s} raw {r['raw']:.4f}  aligned {r['aligned']:.4f}", flush=True)
            if args.reseed:
                values = [whole["aligned"], *(score(factory, part)["aligned"] for part in reseeded)]
                print(f"  aligned with seeds + 1000 k, k = 0..{args.reseed}: "
                      f"{', '.join(f'{v:.4f}' for v in values)}; mean {np.mean(values):.4f} "
                      f"sd {np.std(values, ddof=1):.4f}", flush=True)


if __name__ == "__main__":
    main()
