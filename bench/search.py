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
from evo.fitness.fitness import Objective
from evo.search.parallel import Evaluator, evaluate_one
from evo.search.random_search import RandomSearch
from evo.estimator.registry import space_from_dict
from evo.estimator.climber.space import ClimberSpace as SearchSpace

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
    p.add_argument("--repeats", type=int, default=3, help="timed generations per worker count in (a) (default: 3)")
    p.add_argument("--ceiling", action="store_true",
                   help="also time the generation as two independent processes (what the machine allows)")
    p.add_argument("--skip-quality", action="store_true", help="only (a) and (b)")
    return p.parse_args()


def timed_task(config: Any, specs: tuple, objective: Any, aggregate: str, in_worker: bool = False) -> tuple:
    """What the bench's workers run: :func:`evaluate_one` and the CPU seconds it took there."""
    t0 = time.thread_time()
    result = evaluate_one(config, specs, objective, aggregate, in_worker)
    return result, time.thread_time() - t0


def timed_generations(space: Any, specs, genomes, repeats: int) -> list[tuple[float, float, float, float]]:
    """``repeats`` generations on 1 worker and on 2 loky workers, alternated (so that a change
    in the machine's load falls on both), after a whole generation on each to warm them
    (every worker process loads the compiled code and simulates the scenarios once); per
    repeat: (wall 1, wall 2, tasks' CPU s on 1, tasks' CPU s on 2)."""
    configs = [space.decode(g) for g in genomes]
    out = []
    with Evaluator(specs, n_jobs=1) as one, Evaluator(specs, n_jobs=2) as two:
        calls = [(c, one.specs, one.objective, one.aggregate) for c in configs]
        for ev in (one, two):
            ev._run(timed_task, calls)
        for _ in range(repeats):
            row = []
            for ev in (one, two):
                t0 = time.perf_counter()
                done = ev._run(timed_task, calls)
                row.append((time.perf_counter() - t0, sum(cpu for _, cpu in done)))
            out.append((row[0][0], row[1][0], row[0][1], row[1][1]))
    return out


def _half(space: Any, specs: tuple, genomes, part: int, barrier: Any, out: Any) -> None:
    """In a plain process: warm, wait for the other half, then time every other config."""
    configs = [space.decode(g) for g in genomes]
    objective = Objective()
    for c in configs[part::2]:
        evaluate_one(c, specs, objective, "mean")
    barrier.wait()
    t0, c0 = time.perf_counter(), time.thread_time()
    for c in configs[part::2]:
        evaluate_one(c, specs, objective, "mean")
    out.put((time.perf_counter() - t0, time.thread_time() - c0))


def ceiling(space: Any, specs, genomes) -> tuple[float, float]:
    """The same generation split in two halves run by two independent processes started
    together (no pool, no parent in the loop): (wall of the slower, CPU share), what this
    machine gives two processes at the moment, the ceiling of any 2-worker speed-up."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    barrier, out = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_half, args=(space, tuple(specs), genomes, k, barrier, out)) for k in (0, 1)]
    for p in procs:
        p.start()
    done = [out.get() for _ in procs]
    for p in procs:
        p.join()
    wall = max(w for w, _ in done)
    return wall, sum(c for _, c in done) / (2 * wall)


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
    runs = timed_generations(space, specs, genomes, args.repeats)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    rows = []
    for k, (w1, w2, c1, c2) in enumerate(runs, 1):
        # CPU share: the tasks' CPU seconds per wall second and worker; below 1 on 2 workers
        # with the 1-worker share near 1 means the workers waited (for the parent or the pool),
        # with both below 1 that other processes held the cores.
        rows.append([k, f"{w1:.2f}", f"{w2:.2f}", f"{w1 / w2:.2f}", f"{c1 / w1:.2f}", f"{c2 / (2 * w2):.2f}"])
    best1, best2 = min(r[0] for r in runs), min(r[1] for r in runs)
    print(f"\n(a)/(b) one generation of {args.population} evaluations ({family}), {args.repeats} repeats, "
          f"1 and 2 loky workers alternated")
    print(tabulate(rows, headers=["repeat", "1 worker s", "2 workers s", "speed-up", "CPU share 1", "CPU share 2"],
                   tablefmt="github"))
    rows = [["1 worker", f"{best1:.2f}", f"{args.population / best1:.2f}", f"{args.population * frames / best1:,.0f}",
             "1.00"],
            ["2 workers (loky)", f"{best2:.2f}", f"{args.population / best2:.2f}",
             f"{args.population * frames / best2:,.0f}", f"{best1 / best2:.2f}"]]
    if args.ceiling:
        # After the alternated repeats, against the 1-worker repeat around it in time.
        wall, share = ceiling(space, specs, genomes)
        print(f"\nceiling: the same generation as two independent processes: {wall:.2f} s (CPU share {share:.2f}), "
              f"{runs[-1][0] / wall:.2f}x the last 1-worker repeat ({runs[-1][0]:.2f} s)")
    print("\nfastest repeat of each")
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
