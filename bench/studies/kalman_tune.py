"""Tune the kalman family's deviations by measurement: scipy's differential evolution over
the log of :data:`evo.estimator.kalman.KALMAN_GENES` on a small training set, then write
the best config (the quick search behind docs/model.md "Kalman family").

    python bench/studies/kalman_tune.py --regime fast --out runs/kalman/fast.toml [--maxiter 20] [--seed 1]
    python bench/studies/kalman_tune.py --gyro --set train-noisy+gyro --regime all --out runs/kalman-gyro/kalman-gyro.toml

With ``--gyro`` the base config becomes its gyro form (:func:`evo.estimator.kalman.config.gyro_config`
unless the base already uses the gyro) and the genes are :data:`KALMAN_GENES_WITH_GYRO`.

Deterministic for a seed (DE's own seed; the scenarios are seeded). Objective:
``aligned_positions_mae`` (default) or ``positions_mae``, pooled over the set.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

sys.path.insert(0, str(Path(__file__).resolve().parent))
from kalman_eval import kalman, scenarios_of, score  # noqa: E402

from evo.estimator.kalman import KALMAN_GENES, KalmanConfig, load_kalman_config, save_kalman_config  # noqa: E402
from evo.estimator.kalman.config import KALMAN_GENES_WITH_GYRO, gyro_config  # noqa: E402
from evo.estimator.kalman.space import _value  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regime", required=True)
    ap.add_argument("--set", default="train")
    ap.add_argument("--count", type=int, default=2)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--objective", default="aligned", choices=("aligned", "raw", "both"))
    ap.add_argument("--maxiter", type=int, default=20)
    ap.add_argument("--popsize", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--base", help="a kalman config TOML whose structural settings to keep (default: the defaults)")
    ap.add_argument("--set-key", action="append", default=[], metavar="KEY=VALUE",
                    help="a structural setting (state, iterations, saturation, start, clamp)")
    ap.add_argument("--gyro", action="store_true", help="tune the gyro form: gyro genes too (a +gyro set)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    base = load_kalman_config(args.base) if args.base else KalmanConfig()
    for kv in args.set_key:
        key, _, value = kv.partition("=")
        parsed = {"true": True, "false": False}.get(value, int(value) if value.isdigit() else value)
        base = replace(base, **{key: parsed})
    genes = KALMAN_GENES
    if args.gyro:
        # the calibration start does not use init_angle: the default keeps the result in the gyro space
        base = replace(base if base.gyro else gyro_config(base), init_angle=KalmanConfig().init_angle)
        genes = KALMAN_GENES_WITH_GYRO
    scs = scenarios_of(f"{args.set}/{args.regime}", count=args.count, duration=args.duration)
    names = [g[0] for g in genes]
    bounds = [(np.log(lo), np.log(hi)) for _, lo, hi in genes]
    calls = [0]
    t0 = time.perf_counter()

    def config_of(z: np.ndarray) -> KalmanConfig:
        return base.with_genes(dict(zip(names, (float(v) for v in np.exp(z)))))

    def objective(z: np.ndarray) -> float:
        calls[0] += 1
        r = score(kalman(config_of(z)), scs)
        return {"aligned": r["aligned"], "raw": r["raw"], "both": r["aligned"] + r["raw"]}[args.objective]

    start = base.with_genes({})
    x0 = np.log([_value(start, n) for n in names])
    x0 = np.clip(x0, [b[0] for b in bounds], [b[1] for b in bounds])
    print(f"start: {objective(x0):.4f} ({args.objective}, {sum(len(s) for s in scs)} frames)", flush=True)

    def progress(xk, convergence=0.0):
        print(f"  {calls[0]} evaluations, {time.perf_counter() - t0:.0f} s, best {objective(xk):.4f}", flush=True)

    res = differential_evolution(objective, bounds, x0=x0, seed=args.seed, maxiter=args.maxiter,
                                 popsize=args.popsize, polish=False, tol=1e-4, callback=progress)
    best = config_of(res.x)
    r = score(kalman(best), scs)
    best = replace(best, provenance=(("tuned_by", "bench/studies/kalman_tune.py"), ("regime", args.regime),
                                     ("scenario_set", f"{args.set} {args.count} x {args.duration:g} s"),
                                     ("objective", args.objective), ("seed", str(args.seed)),
                                     ("maxiter", str(args.maxiter)), ("popsize", str(args.popsize)),
                                     ("evaluations", str(calls[0])),
                                     ("train_raw_mae", f"{r['raw']:.4f}"), ("train_aligned_mae", f"{r['aligned']:.4f}")))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    save_kalman_config(best, args.out, header=f"Kalman config tuned on {args.set}/{args.regime} by bench/studies/kalman_tune.py")
    print(f"best: raw {r['raw']:.4f} aligned {r['aligned']:.4f} heading {r['heading']:.1f} deg; wrote {args.out}")


if __name__ == "__main__":
    main()
