"""Benchmark of the search (docs/search.md "Benchmark"; SPEC §6).

(a) one generation on 2 workers against 1 (wall time and speed-up; target >= 1.8x on an
    idle 2-core machine), (b) evaluations per second, (c) search quality at an equal
    evaluation budget on the same fitness and genome encoding: the GA, random search and
    ``scipy.optimize.differential_evolution`` (in the space's unit cube, ``polish=False``,
    ``popsize``/``maxiter`` set so its evaluation count is the budget; only the first
    ``budget`` evaluations count), best score after the budget, over several seeds.

No strategy gets the hand-set seeds here, so all three start from random points.

``--estimator kalman`` times (a)/(b) on the family a long run spends its time in now: the
Kalman filter with its hypothesis bank (the quickstart's space, ``family = "kalman"``,
``bank = true``; issue 27 item 3), on the quickstart's scenarios (``--regime all``: one per
regime). (c) is the climber's only (the kalman bank's quality is docs/model.md's subject).

    python bench/search.py                        # default: finishes in a few minutes on 2 cores
    python bench/search.py --budget 400 --seeds 3 --duration 20 --population 32
    python bench/search.py --estimator kalman --regime all --skip-quality
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

from typing import Any

import numpy as np
from scipy.optimize import differential_evolution
from tabulate import tabulate

from evo.fitness.scenarios import scenario_set
from evo.search.settings import ALL_REGIMES
from evo.search.ga import GeneticAlgorithm
from evo.search.parallel import Evaluator
from evo.search.random_search import RandomSearch
from evo.estimator.registry import space_from_dict
from evo.estimator.space import ClimberSpace as SearchSpace

#: The quickstart's kalman space (evo/cli/quickstart.py BANK_SPACE): the bank of hypotheses.
KALMAN_BANK = {"family": "kalman", "bank": True}


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--estimator", choices=("climber", "kalman"), default="climber",
                   help="the family of (a)/(b): the climber (default) or the kalman bank (the quickstart's space)")
    p.add_argument("--regime", default="fast")
    p.add_argument("--count", type=int, default=1, help="training scenarios (default: 1)")
    p.add_argument("--duration", type=float, default=20.0, help="seconds per scenario (default: 20)")
    p.add_argument("--halvings", type=int, default=16, help="climber halvings, fixed (default: 16)")
    p.add_argument("--population", type=int, default=24, help="generation size for (a) and the GA (default: 24)")
    p.add_argument("--budget", type=int, default=240, help="evaluations per search in (c) (default: 240)")
    p.add_argument("--seeds", type=int, default=3, help="seeds per strategy in (c) (default: 3)")
    p.add_argument("--n-jobs", type=int, default=2, help="workers for (c) (default: 2)")
    p.add_argument("--skip-quality", action="store_true", help="only (a) and (b)")
    return p.parse_args()


def timed_generation(space: Any, specs, genomes, n_jobs: int) -> float:
    configs = [space.decode(g) for g in genomes]
    with Evaluator(specs, n_jobs=n_jobs) as ev:
        ev.evaluate(configs[: max(n_jobs, 2)])  # warm the workers: start-up, numba cache, scenario cache
        t0 = time.perf_counter()
        ev.evaluate(configs)
        return time.perf_counter() - t0


class Budgeted:
    """A fitness over unit vectors that counts evaluations and remembers the best of the first ``budget``."""

    def __init__(self, space: SearchSpace, evaluator: Evaluator, budget: int) -> None:
        self.space, self.evaluator, self.budget = space, evaluator, budget
        self.n, self.best = 0, math.inf

    def scores(self, genomes) -> list[float]:
        s = [r.score for r in self.evaluator.evaluate([self.space.decode(g) for g in genomes])]
        for v in s:
            if self.n < self.budget:
                self.best = min(self.best, v)
            self.n += 1
        return s


def run_strategy(strategy, fit: Budgeted) -> float:
    while fit.n < fit.budget:
        g = strategy.ask(min(strategy.batch_size, fit.budget - fit.n))
        strategy.tell(g, fit.scores(g))
    return fit.best


def run_de(space: SearchSpace, fit: Budgeted, seed: int) -> float:
    d = space.genes.dim
    popsize = 1                                  # scipy's population is popsize * d
    maxiter = max(math.ceil(fit.budget / (popsize * d)) - 1, 0)   # extra evaluations past the budget are not counted

    def mapper(func, xs):                        # evaluate a whole DE generation in parallel
        xs = list(xs)
        return fit.scores([space.genes.from_unit(np.asarray(x)) for x in xs])

    differential_evolution(lambda x: 0.0, [(0.0, 1.0)] * d, maxiter=maxiter, popsize=popsize, polish=False,
                           tol=0.0, atol=0.0, rng=seed, updating="deferred", workers=mapper)
    return fit.best


def main() -> int:
    args = parse()
    climber = SearchSpace(halvings=args.halvings)
    space = climber if args.estimator == "climber" else space_from_dict(KALMAN_BANK, "<bench>")
    regimes = ALL_REGIMES if args.regime == "all" else (args.regime,)
    specs = [s for r in regimes for s in scenario_set("train", r, count=args.count, duration=args.duration)]
    frames = sum(len(s.simulate()) for s in specs)
    family = f"climber, halvings {args.halvings}" if args.estimator == "climber" else "kalman bank"
    print(f"fitness: {len(specs)} x {args.duration:g} s {args.regime} training scenarios ({frames} frames), "
          f"{family}; {space.genes.dim} genes; cores: {os.cpu_count()}; "
          f"load average {os.getloadavg()[0]:.2f}")
    genomes = space.genes.sample(args.population, np.random.default_rng(0))
    t1 = timed_generation(space, specs, genomes, 1)
    t2 = timed_generation(space, specs, genomes, 2)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    rows = [["1 worker", f"{t1:.2f}", f"{args.population / t1:.2f}", f"{args.population * frames / t1:,.0f}", "1.00"],
            ["2 workers (loky)", f"{t2:.2f}", f"{args.population / t2:.2f}", f"{args.population * frames / t2:,.0f}",
             f"{t1 / t2:.2f}"]]
    print(f"\n(a)/(b) one generation of {args.population} evaluations")
    print(tabulate(rows, headers=["", "wall s", "evals/s", "frames/s", "speed-up"], tablefmt="github"))
    if args.skip_quality:
        return 0
    space = climber
    print(f"\n(c) best positions_mae after {args.budget} evaluations "
          f"({args.seeds} seeds, {args.n_jobs} workers)")
    results: dict[str, list[float]] = {"GA": [], "random search": [], "differential evolution": []}
    t0 = time.perf_counter()
    with Evaluator(specs, n_jobs=args.n_jobs) as ev:
        for seed in range(args.seeds):
            results["GA"].append(run_strategy(GeneticAlgorithm(space.genes, population=args.population, seed=seed, key=space.key),
                                              Budgeted(space, ev, args.budget)))
            results["random search"].append(run_strategy(RandomSearch(space.genes, population=args.population, seed=seed, key=space.key),
                                                         Budgeted(space, ev, args.budget)))
            results["differential evolution"].append(run_de(space, Budgeted(space, ev, args.budget), seed))
            print(f"  seed {seed}: " + ", ".join(f"{k} {v[-1]:.4f}" for k, v in results.items()), file=sys.stderr)
    rows = [[k, f"{statistics.mean(v):.4f}", f"{min(v):.4f}", f"{max(v):.4f}", " ".join(f"{x:.4f}" for x in v)]
            for k, v in results.items()]
    print(tabulate(rows, headers=["strategy", "mean best", "min", "max", "per seed"], tablefmt="github"))
    print(f"(c) took {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
