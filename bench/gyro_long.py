"""Gyros over long streams: end-point MAE and heading error per minute of kalman configs on the
heldout-long+gyro streams (5 minutes of motion after a 1-s calibration hold, the held-out gyro
model whose bias walks), or on one 30-minute stream (issue 24 item 2, "Targets";
docs/model.md "Kalman with gyros").

    python bench/gyro_long.py runs/kalman-gyro/kalman-gyro.toml runs/kalman-gyro/kalman-gyro-bias.toml \
        [--regimes slow,medium] [--count 3]
    python bench/gyro_long.py CONFIG ... --minutes 30 [--regime slow]   # the 30-minute stream

Its targets: ≤ 0.05 m end-point MAE in every minute, heading error ≤ 5° in minute 5, ≤ 10°
after 30 minutes. Nothing here is asserted: read the numbers (it prints whether each is met).
The 30-minute stream has seed :data:`evo.fitness.scenarios.BENCH_LONG_SEED` + regime index,
disjoint from every set; it is not in the tests (about 60,000 frames a config).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from evo.estimator import estimate
from evo.estimator.kalman import load_kalman_config
from evo.fitness.minutes import mean_minutes, mean_without_hold, minute_errors, minutes_note, without_hold
from evo.fitness.scenarios import (BENCH_LONG_SEED, GYRO_CALIBRATION, HELDOUT_GYRO, long_spec, regime_index,
                                   scenario_set, with_gyro)


def long_stream(regime: str, minutes: float) -> list:
    """The bench's long stream: ``minutes`` of motion after the 1-s hold, the held-out gyro model."""
    spec = long_spec(BENCH_LONG_SEED + regime_index(regime), regime, 60.0 * minutes + GYRO_CALIBRATION, 0.03, 0,
                     f"bench-long-{regime}-{minutes:g}min")
    return [with_gyro(spec, HELDOUT_GYRO)]


def table(name: str, where: str, scenarios: list, config) -> dict[str, float]:
    t0 = time.perf_counter()
    per, free = [], []
    for sc in scenarios:
        est = estimate(config, sc)
        f = sc.frames
        per.append(minute_errors(f.t, f.angles, est, sc.geometry, sc.spec.calibration))
        free.append(without_hold(f.t, f.angles, est, sc.geometry, sc.spec.calibration))
    m = mean_minutes(per)
    n = max(p.minutes for p in per)
    pos = [m[f"minute_{k}_positions_mae"] for k in range(1, n + 1)]
    head = [m[f"minute_{k}_heading_mae"] for k in range(1, n + 1)]
    h = mean_without_hold(free)
    shown = range(n) if n <= 10 else [*range(5), *range(9, n, 5)]
    print(f"{name:28s} {where:24s} " + " ".join(f"m{k + 1}:{pos[k]:.3f}/{head[k]:.1f}°" for k in shown)
          + f"  | no-hold {h['no_hold_positions_mae']:.4f} m {h['no_hold_heading_mae']:.1f}°"
          + f"  | worst minute {max(pos):.3f} m ({'met' if max(pos) <= 0.05 else 'NOT met'} ≤0.05)"
          + (f", minute 5 {head[4]:.1f}° ({'met' if head[4] <= 5 else 'NOT met'} ≤5°)" if n >= 5 else "")
          + (f", minute 30 {head[29]:.1f}° ({'met' if head[29] <= 10 else 'NOT met'} ≤10°)" if n >= 30 else "")
          + f"  [{time.perf_counter() - t0:.0f} s]", flush=True)
    note = minutes_note(per, [sc.spec.label for sc in scenarios])
    if note:
        print("   ", note)
    return m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--regimes", default="slow,medium")
    ap.add_argument("--count", type=int, default=3, help="heldout-long streams per regime (default 3)")
    ap.add_argument("--minutes", type=float, default=None, help="one stream of this many minutes instead")
    ap.add_argument("--per-stream", action="store_true", help="also one line per stream")
    args = ap.parse_args()
    configs = {Path(p).stem: load_kalman_config(p) for p in args.configs}
    print("per minute: raw end-point MAE (m) / mean |heading error| (deg), mean over the streams")
    for regime in args.regimes.split(","):
        if args.minutes:
            scs, where = [s.simulate() for s in long_stream(regime, args.minutes)], f"{args.minutes:g} min/{regime}"
        else:
            scs = [s.simulate() for s in scenario_set("heldout-long+gyro", regime, count=args.count)]
            where = f"heldout-long+gyro/{regime}"
        for name, cfg in configs.items():
            table(name, where, scs, cfg)
            if args.per_stream:
                for sc in scs:
                    table(f"  {name}", sc.spec.label, [sc], cfg)


if __name__ == "__main__":
    main()
