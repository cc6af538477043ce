"""Refine a kalman config locally: CMA-ES (pycma, the peers extra) on the log of its
deviations, the wrist's pulls, the hand's read-out deviation and the offsets' dynamic scale,
started at the config itself, on one regime of a training set (issue 11; docs/model.md
"Reading out the hand's turn"). Where ``evo evolve`` searches a space from its seed, this
searches around a config the evolved runs and the measurements already placed well.

    python bench/studies/kalman_refine.py --base runs/kalman/pull-slow-fit.toml --regime slow \
        --count 12 --duration 60 --evaluations 200 --out runs/kalman/slow-refined.toml

A base without the read-out starts it at 0.6 rad, one without the offsets' weighting at
2 m/s² (both chosen on training data). Deterministic for a seed: pycma's own seed, seeded
scenarios, results in the order asked (evo's :class:`~evo.search.parallel.Evaluator`, 2 loky
workers by default). Each generation's best so far is written to --out (atomically), so an
interrupted run leaves its best. Objective: ``aligned_positions_mae``, pooled over the set.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from evo.estimator.kalman import KalmanConfig, load_kalman_config, save_kalman_config
from evo.fitness.scenarios import scenario_set
from evo.search.parallel import Evaluator

#: The refined numbers, in the order of a genome.
NAMES: tuple[str, ...] = (*(f"process_a{j}" for j in range(1, 8)), "measurement_upper", "measurement_fore",
                          "measurement_hand", "pull_a5", "pull_a6", "pull_a7", "hand_readout", "offset_dynamics")


def genome_of(config: KalmanConfig) -> np.ndarray:
    return np.log([*config.process, *config.measurement, *config.pull[4:7], config.hand_readout,
                   config.offset_dynamics])


def config_of(base: KalmanConfig, z: np.ndarray) -> KalmanConfig:
    v = [float(x) for x in np.exp(z)]
    return replace(base, process=tuple(v[:7]), measurement=tuple(v[7:10]), pull=(*base.pull[:4], *v[10:13]),
                   hand_readout=v[13], offset_dynamics=v[14])


def main() -> None:
    import cma

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the kalman config TOML to start from")
    ap.add_argument("--regime", default="slow")
    ap.add_argument("--set", default="train-noisy")
    ap.add_argument("--count", type=int, default=12)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--evaluations", type=int, default=200)
    ap.add_argument("--popsize", type=int, default=10)
    ap.add_argument("--sigma0", type=float, default=0.2, help="CMA's start step on the log scale")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    base = load_kalman_config(args.base).without_provenance()
    base = replace(base, hand_readout=base.hand_readout or 0.6, offset_dynamics=base.offset_dynamics or 2.0)
    specs = scenario_set(args.set, args.regime, count=args.count, duration=args.duration)
    z0 = genome_of(base)
    t0 = time.perf_counter()
    with Evaluator(specs, "aligned_positions_mae", "pooled", n_jobs=args.n_jobs) as ev:
        best = (ev.evaluate([config_of(base, z0)])[0].score, z0)
        print(f"start: {best[0]:.5f} ({len(specs)} x {args.duration:g} s of {args.set}/{args.regime})", flush=True)
        es = cma.CMAEvolutionStrategy(z0, args.sigma0, {"popsize": args.popsize, "seed": args.seed,
                                                        "maxfevals": args.evaluations, "verbose": -9})
        while not es.stop():
            xs = es.ask()
            scores = [r.score for r in ev.evaluate([config_of(base, x) for x in xs])]
            es.tell(xs, scores)
            i = int(np.argmin(scores))
            if scores[i] < best[0]:
                best = (scores[i], np.array(xs[i]))
            print(f"  {es.countevals} evaluations, {time.perf_counter() - t0:.0f} s, generation best "
                  f"{scores[i]:.5f}, best {best[0]:.5f}", flush=True)
            provenance = (("refined_by", "bench/studies/kalman_refine.py"), ("base", args.base), ("regime", args.regime),
                          ("scenario_set", f"{args.set} {args.count} x {args.duration:g} s"),
                          ("objective", "aligned_positions_mae"), ("seed", str(args.seed)),
                          ("evaluations", str(es.countevals)), ("train_aligned_mae", f"{best[0]:.5f}"))
            save_kalman_config(replace(config_of(base, best[1]), provenance=provenance), args.out,
                               header=f"{args.base} refined on {args.set}/{args.regime} by bench/studies/kalman_refine.py")
    print(f"best: {best[0]:.5f}; " + ", ".join(f"{n} {v:.4g}" for n, v in zip(NAMES, np.exp(best[1])))
          + f"; wrote {args.out}")


if __name__ == "__main__":
    main()
