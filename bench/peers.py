"""Search power against the real peers at an equal evaluation budget (issue 12 item 1;
docs/search.md "Search power"; SPEC §6). Over 300 lines because it holds one adapter per
peer, the resumable results file and the report in one runnable script.

Every optimiser sees x in [0, 1]^dim and the genome is ``space.genes.from_unit(x)`` (the
climber's default space, :class:`~evo.estimator.climber.space.ClimberSpace`), scored by evo's own
fitness (positions MAE over ``scenario_set("train", regime, count, duration)``) through one
:class:`~evo.search.parallel.Evaluator` (``--n-jobs`` workers), a batch at a time, so every
tool gets the same parallelism. Nobody gets the hand-set seeds. Peers (``pip install -e
'.[peers]'``), each given the seed:

- ``tpe``: Optuna's ``TPESampler(multivariate=True, constant_liar=True)``, batches of
  ``--batch`` trials through ``study.ask()`` / ``study.tell()`` (``group`` only matters for
  conditional spaces; this one is fixed).
- ``optuna-cma``: Optuna's ``CmaEsSampler`` (defaults), batches of ``--batch``.
- ``pycma``: ``cma.CMAEvolutionStrategy([0.5]*dim, 0.25, bounds [0, 1])`` (pycma's advice:
  sigma0 about a quarter of the domain), its natural batch ``es.popsize``; pycma's seed is
  ``seed + 1`` because its seed 0 means "from the clock".
- ``de``: ``scipy.optimize.differential_evolution`` as in ``bench/search.py`` (popsize 1,
  i.e. one genome per gene per generation, ``polish=False``, deferred updating, whole
  generations through ``workers``).
- every registered evo strategy (``evo.search.registry.STRATEGIES``) with its defaults and
  its natural batch (``ga``, ``random``, ``cma``, ...); ``NAME:key=value:...`` is a variant
  with some parameters set (e.g. ``cma:margin=0``).

One run per (strategy, regime, seed) goes to the largest budget and records every score in
evaluation order; the best at any smaller budget is read off its best-so-far curve. Every
run is a row of ``OUT/results.csv`` (rewritten atomically after each run), so an
interrupted benchmark resumes: rows already there (same strategy, regime, seed, scenario
count and duration, at least the largest budget) are not run again. Printed per (regime,
budget, strategy): runs, mean, median, quartiles of the best; and a paired Wilcoxon
signed-rank test (``scipy.stats.wilcoxon``, paired by seed, two-sided) of the reference
strategy (evo's default) against every other. ``OUT/curves_<regime>.png``: median best so
far and its quartile band against evaluations. Two benchmarks run at once need two ``--out``
folders (each rewrites its own file); ``--also OTHER/results.csv`` reports them together.

    python bench/peers.py                                      # the full benchmark (10 seeds, hours)
    python bench/peers.py --seeds 3 --budgets 240,480 --regimes medium --out runs/peers-reduced
    python bench/peers.py --out runs/peers-reduced --report-only --reference cma
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Callable

import numpy as np

from evo.atomic import atomic_path, atomic_write_text
from evo.estimator.climber.space import ClimberSpace
from evo.fitness.scenarios import scenario_set
from evo.search.parallel import Evaluator
from evo.search.registry import DEFAULT_STRATEGY, STRATEGIES

PEERS = ("tpe", "optuna-cma", "pycma", "de")
FIELDS = ("strategy", "regime", "seed", "count", "duration", "evaluations", "wall_s", "best", "scores")


class Budget(Exception):
    """Raised inside a peer's loop when the evaluation budget is spent."""


class Tracker:
    """Scores unit vectors (or genomes) up to ``budget`` evaluations and records every score."""

    def __init__(self, space: ClimberSpace, evaluator: Evaluator, budget: int) -> None:
        self.space, self.evaluator, self.budget = space, evaluator, budget
        self.scores: list[float] = []

    @property
    def left(self) -> int:
        return self.budget - len(self.scores)

    def genomes(self, genomes: list[np.ndarray]) -> list[float]:
        """Scores of the first ``left`` genomes (the rest of a batch past the budget is not run)."""
        genomes = list(genomes)[: self.left]
        s = [r.score for r in self.evaluator.evaluate([self.space.decode(g) for g in genomes])]
        self.scores.extend(s)
        return s

    def units(self, xs: list[np.ndarray]) -> list[float]:
        return self.genomes([self.space.genes.from_unit(np.clip(np.asarray(x, float), 0, 1)) for x in xs])


def evo_variant(name: str) -> tuple[str, dict]:
    """``"cma:margin=0:population=24"`` -> ("cma", {"margin": 0.0, "population": 24}): an evo
    strategy with some parameters set (each variant is its own row in the results)."""
    base, *sets = name.split(":")
    params = {}
    for item in sets:
        k, _, v = item.partition("=")
        params[k] = int(v) if v.lstrip("-").isdigit() else float(v)
    return base, params


def run_evo(name: str, seed: int, t: Tracker, batch: int) -> None:
    base, params = evo_variant(name)
    s = STRATEGIES[base](t.space.genes, seed=seed, key=t.space.key, **params)
    while t.left > 0:
        n = min(s.batch_size, t.left) if s.batch_sizes == "generation" else min(batch, t.left)
        g = s.ask(n)
        s.tell(g, t.genomes(g))


def run_optuna(sampler, t: Tracker, batch: int) -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=sampler, direction="minimize")
    names = [f"x{i}" for i in range(t.space.genes.dim)]
    while t.left > 0:
        trials = [study.ask() for _ in range(min(batch, t.left))]
        xs = [[tr.suggest_float(n, 0.0, 1.0) for n in names] for tr in trials]
        for tr, v in zip(trials, t.units(xs)):
            study.tell(tr, v if math.isfinite(v) else 1e300)


def run_tpe(seed: int, t: Tracker, batch: int) -> None:
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # multivariate is "experimental"
        run_optuna(optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True), t, batch)


def run_optuna_cma(seed: int, t: Tracker, batch: int) -> None:
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run_optuna(optuna.samplers.CmaEsSampler(seed=seed), t, batch)


def run_pycma(seed: int, t: Tracker, batch: int) -> None:
    import cma

    d = t.space.genes.dim
    es = cma.CMAEvolutionStrategy([0.5] * d, 0.25, {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9})
    while t.left > 0:
        xs = es.ask()
        f = t.units(xs)
        if len(f) < len(xs):
            return
        es.tell(xs, [v if math.isfinite(v) else 1e300 for v in f])


def run_de(seed: int, t: Tracker, batch: int) -> None:
    from scipy.optimize import differential_evolution

    def mapper(func: Callable, xs) -> list[float]:
        xs = list(xs)
        f = t.units(xs)
        if t.left <= 0:
            raise Budget
        return f

    try:
        differential_evolution(lambda x: 0.0, [(0.0, 1.0)] * t.space.genes.dim, maxiter=100_000, popsize=1,
                               polish=False, tol=0.0, atol=0.0, rng=seed, updating="deferred", workers=mapper)
    except Budget:
        pass


RUNNERS = {"tpe": run_tpe, "optuna-cma": run_optuna_cma, "pycma": run_pycma, "de": run_de}


def run_case(name: str, seed: int, space: ClimberSpace, evaluator: Evaluator, budget: int, batch: int) -> list[float]:
    """Every score of one search of ``budget`` evaluations, in evaluation order."""
    t = Tracker(space, evaluator, budget)
    if evo_variant(name)[0] in STRATEGIES:
        run_evo(name, seed, t, batch)
    else:
        RUNNERS[name](seed, t, batch)
    return t.scores


# --- results file -----------------------------------------------------------------------

def read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    from evo.errors import EvoError

    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    for line, r in enumerate(rows, start=2):
        try:
            r["scores"] = [float(v) for v in r["scores"].split()]
            case_key(r)
            if not r["scores"]:
                raise ValueError("no scores")
        except (KeyError, ValueError, TypeError, AttributeError) as exc:
            raise EvoError(f"{path}: line {line}: not a row bench/peers.py writes ({type(exc).__name__}: {exc})") from None
    return rows


def write_rows(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, FIELDS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({**r, "scores": " ".join(repr(float(v)) for v in r["scores"])})
    atomic_write_text(path, buf.getvalue())


def merge_rows(rows: list[dict], others: list[list[dict]]) -> list[dict]:
    """``rows`` plus the rows of ``others`` for cases ``rows`` lacks (a benchmark run in two
    folders at once, each writing its own results file, reported together)."""
    seen = {case_key(r) for r in rows}
    out = list(rows)
    for extra in others:
        for r in extra:
            if case_key(r) not in seen:
                seen.add(case_key(r))
                out.append(r)
    return out


def case_key(r: dict) -> tuple:
    return (r["strategy"], r["regime"], int(r["seed"]), int(r["count"]), float(r["duration"]))


def run_all(strategies: list[str], regimes: list[str], seeds: int, budget: int, count: int, duration: float,
            n_jobs: int, batch: int, out: Path, log=print) -> list[dict]:
    """Run every missing (strategy, regime, seed) to ``budget``; all rows of ``out/results.csv``."""
    path = out / "results.csv"
    rows = read_rows(path)
    done = {case_key(r) for r in rows if len(r["scores"]) >= budget}
    space = ClimberSpace()
    for regime in regimes:
        specs = scenario_set("train", regime, count=count, duration=duration)
        todo = [(n, s) for s in range(seeds) for n in strategies if (n, regime, s, count, float(duration)) not in done]
        if not todo:
            continue
        with Evaluator(specs, n_jobs=n_jobs) as ev:
            for name, seed in todo:
                t0 = time.perf_counter()
                scores = run_case(name, seed, space, ev, budget, batch)
                row = {"strategy": name, "regime": regime, "seed": seed, "count": count, "duration": float(duration),
                       "evaluations": len(scores), "wall_s": round(time.perf_counter() - t0, 2),
                       "best": min(scores), "scores": scores}
                rows = [r for r in rows if case_key(r) != case_key(row)] + [row]
                write_rows(path, rows)
                log(f"  {regime} seed {seed} {name}: best {min(scores):.4f} in {row['wall_s']:.0f} s")
    return rows


# --- report -----------------------------------------------------------------------------

def best_at(scores: list[float], budget: int) -> float:
    return float(np.min(scores[:budget]))


def summary(rows: list[dict], strategies: list[str], regimes: list[str], budgets: list[int],
            reference: str) -> list[list]:
    """Rows of (regime, budget, strategy, runs, mean, median, q1, q3, wilcoxon p vs reference, better)."""
    from scipy.stats import wilcoxon

    table = []
    for regime in regimes:
        for b in budgets:
            best = {n: {int(r["seed"]): best_at(r["scores"], b) for r in rows
                        if r["strategy"] == n and r["regime"] == regime and len(r["scores"]) >= b}
                    for n in strategies}
            for n in strategies:
                v = np.array(list(best[n].values()))
                if not len(v):
                    continue
                q1, med, q3 = np.percentile(v, [25, 50, 75])
                p, better = math.nan, ""
                if n != reference and reference in best:
                    common = sorted(set(best[n]) & set(best[reference]))
                    a = np.array([best[reference][s] for s in common])
                    c = np.array([best[n][s] for s in common])
                    if len(common) and np.any(a != c):
                        p = float(wilcoxon(a, c).pvalue)
                        better = reference if np.median(a - c) < 0 else n
                table.append([regime, b, n, len(v), v.mean(), med, q1, q3, p, better])
    return table


def plot(rows: list[dict], strategies: list[str], regime: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    for n in strategies:
        curves = [np.minimum.accumulate(r["scores"]) for r in rows if r["strategy"] == n and r["regime"] == regime]
        if not curves:
            continue
        m = min(len(c) for c in curves)
        c = np.array([c[:m] for c in curves])
        x = np.arange(1, m + 1)
        q1, med, q3 = np.percentile(c, [25, 50, 75], axis=0)
        (line,) = ax.plot(x, med, label=f"{n} ({len(curves)})")
        ax.fill_between(x, q1, q3, color=line.get_color(), alpha=0.15)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best positions MAE so far (m)")
    ax.set_title(f"{regime}: median and quartiles over seeds")
    ax.grid(alpha=0.3)
    ax.legend()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--regimes", default="fast,medium")
    p.add_argument("--budgets", default="240,1000")
    p.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1 per strategy (default: 10)")
    p.add_argument("--strategies", default=",".join([*STRATEGIES, *PEERS]))
    p.add_argument("--reference", default=DEFAULT_STRATEGY, help=f"tested against every other (default: {DEFAULT_STRATEGY})")
    p.add_argument("--count", type=int, default=2, help="training scenarios per regime (default: 2)")
    p.add_argument("--duration", type=float, default=20.0, help="seconds per scenario (default: 20)")
    p.add_argument("--n-jobs", type=int, default=2)
    p.add_argument("--batch", type=int, default=24, help="batch of the optuna samplers and of 'any'-batch strategies")
    p.add_argument("--out", type=Path, default=Path("runs/peers"))
    p.add_argument("--report-only", action="store_true", help="only read OUT/results.csv and report")
    p.add_argument("--also", type=Path, action="append", default=[], metavar="CSV",
                   help="report the rows of another results file too (those of OUT win on the same case); repeatable")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    from tabulate import tabulate

    args = parse(argv)
    strategies = [s for s in args.strategies.split(",") if s]
    regimes = [r for r in args.regimes.split(",") if r]
    try:
        budgets = sorted(int(b) for b in args.budgets.split(","))
    except ValueError:
        print(f"peers: --budgets must be integers, got {args.budgets!r}", file=sys.stderr)
        return 2
    unknown = [s for s in strategies if evo_variant(s)[0] not in STRATEGIES and s not in PEERS]
    if (unknown and not args.report_only) or not budgets or budgets[0] < 1:
        print(f"peers: unknown strategy {unknown} (known: {', '.join([*STRATEGIES, *PEERS])}) or bad budgets",
              file=sys.stderr)
        return 2
    from evo.errors import EvoError
    from evo.fitness.scenarios import REGIMES

    bad = [r for r in regimes if r not in REGIMES]
    if bad or args.seeds < 1:
        print(f"peers: --regimes must be among {', '.join(REGIMES)} (got {bad}) and --seeds >= 1", file=sys.stderr)
        return 2
    missing = [str(f) for f in args.also if not f.is_file()]
    if missing:  # refused before a long benchmark runs
        print(f"peers: {missing[0]}: no such results file (--also)", file=sys.stderr)
        return 2
    try:
        if not args.report_only:
            args.out.mkdir(parents=True, exist_ok=True)
            rows = run_all(strategies, regimes, args.seeds, budgets[-1], args.count, args.duration, args.n_jobs,
                           args.batch, args.out, log=lambda m: print(m, file=sys.stderr, flush=True))
        else:
            rows = read_rows(args.out / "results.csv")
        rows = merge_rows(rows, [read_rows(f) for f in args.also])
    except EvoError as exc:
        print(f"peers: {exc}", file=sys.stderr)
        return 2
    rows = [r for r in rows if int(r["count"]) == args.count and float(r["duration"]) == args.duration
            and int(r["seed"]) < args.seeds]
    table = summary(rows, strategies, regimes, budgets, args.reference)
    print(f"best positions_mae (m), {args.count} x {args.duration:g} s training scenarios per regime; "
          f"Wilcoxon signed-rank (paired by seed, two-sided) of {args.reference} against each")
    print(tabulate([[*r[:4], *(f"{x:.4f}" for x in r[4:8]), "" if math.isnan(r[8]) else f"{r[8]:.3g}", r[9]]
                    for r in table],
                   headers=["regime", "budget", "strategy", "runs", "mean", "median", "q1", "q3", "p", "better"],
                   tablefmt="github"))
    if args.out.is_dir():
        for regime in regimes:
            plot(rows, strategies, regime, args.out / f"curves_{regime}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
