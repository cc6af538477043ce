"""A small grid over a kalman gyro config's scalar settings, scored per minute on long
*training* streams (issue 24 item 2: tune the gyro-bias states cheaply, never on heldout-long).

    python bench/gyro_bias_grid.py runs/kalman-gyro/kalman-gyro.toml --set gyro_bias=true \
        --grid gyro_bias_init=0.001,0.003,0.01 --grid gyro_bias_walk=0.0001,0.0003,0.001 \
        [--scenarios train-noisy+gyro] [--regimes slow,medium] [--count 2] [--duration 301]

Each candidate's score is the mean over the streams of its worst minute's raw end-point MAE
(m); also printed: the mean over minutes and the mean heading error of the last minute (deg).
The best line is marked; nothing is written. Two more grid keys scale a tuple:
``measurement_scale`` (every accelerometer deviation), ``gyro_scale`` (every gyro-rate one) and
``process_scale`` (every joint's process deviation).
"""

from __future__ import annotations

import argparse
import itertools
import tomllib
from dataclasses import replace

import numpy as np

from evo.estimator import estimate
from evo.estimator.kalman import load_kalman_config
from evo.fitness.minutes import minute_errors
from evo.fitness.scenarios import scenario_set


def _value(text: str):
    return tomllib.loads(f"v = {text}")["v"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="fixed for every candidate")
    ap.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...")
    ap.add_argument("--scenarios", default="train-noisy+gyro")
    ap.add_argument("--regimes", default="slow,medium")
    ap.add_argument("--count", type=int, default=2)
    ap.add_argument("--duration", type=float, default=301.0)
    args = ap.parse_args()
    base = load_kalman_config(args.config)
    fixed = {k: _value(v) for k, v in (s.split("=", 1) for s in args.set)}
    axes = [(k, [_value(x) for x in v.split(",")]) for k, v in (g.split("=", 1) for g in args.grid)]
    scs = [s.simulate() for r in args.regimes.split(",")
           for s in scenario_set(args.scenarios, r, count=args.count, duration=args.duration)]
    print(f"{len(scs)} streams of {args.scenarios} ({args.regimes}, {args.duration:g} s); fixed {fixed}")
    best = None
    for values in itertools.product(*(v for _, v in axes)):
        genes = dict(zip((k for k, _ in axes), values))
        scales = {k: genes[k] for k in ("measurement_scale", "gyro_scale", "process_scale") if k in genes}
        cfg = replace(base, **fixed, **{k: v for k, v in genes.items() if k not in scales})
        if "measurement_scale" in scales:  # every accelerometer deviation times this
            cfg = replace(cfg, measurement=tuple(v * scales["measurement_scale"] for v in cfg.measurement))
        if "process_scale" in scales:  # every joint's process deviation times this
            cfg = replace(cfg, process=tuple(v * scales["process_scale"] for v in cfg.process))
        if "gyro_scale" in scales:  # every gyro-rate deviation times this
            cfg = replace(cfg, gyro_measurement=tuple(v * scales["gyro_scale"] for v in cfg.gyro_measurement))
        worst, mean, last = [], [], []
        for sc in scs:
            f = sc.frames
            m = minute_errors(f.t, f.angles, estimate(cfg, sc), sc.geometry, sc.spec.calibration)
            worst.append(np.nanmax(m.positions_mae))
            mean.append(np.nanmean(m.positions_mae))
            last.append(m.heading_mae[-1])
        score = float(np.mean(worst))
        mark = ""
        if best is None or score < best[0]:
            best, mark = (score, genes), "  <- best so far"
        print(f"{genes}: worst minute {score:.4f} m, mean minute {np.mean(mean):.4f} m, "
              f"last minute heading {np.mean(last):.1f}°{mark}", flush=True)
    print(f"best: {best[1]} ({best[0]:.4f} m)")


if __name__ == "__main__":
    main()
