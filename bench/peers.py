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
- ``default``: the setup ``evo evolve`` gives a user who sets nothing (issue 28 item 1): the
  default strategy with the hand-set seeds in its first generation and the default racing
  (successive halving over the training scenarios, keep 0.5), on the benchmark's training
  set. A candidate raced out counts as one evaluation and is recorded as ``inf`` (its
  ranking key is not a score). ``default:refresh=K`` adds ``evo evolve --refresh K`` (fresh
  training draws every K generations; the hall's re-evaluations count in the budget, and its
  training score is its train pick's on the training set the others had); ``default:spread=L``
  trains on ``positions_mae+Lsd`` (the stability term).

**Held-out score** (issue 28 item 1): after each run, its best config by training score, and
for evo's strategies the hall of fame's top ``--top`` (distinct configs, by training score),
are scored on ``heldout/<regime>`` (``--heldout-count`` per variant x 3 arm variants x
``--heldout-duration`` s), on the motion-capture clips (the ``mocap`` set) and on the
``validation/<regime>`` set (``--validation`` x the training duration; seeds disjoint from
train and held-out). The report prints the training table, then the held-out one: per
strategy the held-out and mocap scores of the train pick (rank 1), of the *validation pick*
(the top-k member best on validation: what ``evo evolve --validation`` makes ``evo export``
take), and of the best of the top-k in hindsight (an oracle, for scale), with a Wilcoxon test
of the reference against each on held-out.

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
    python bench/peers.py --seeds 3 --budgets 480 --regimes medium --out runs/peers-heldout \
        --strategies default,niche,cma,ga,random,tpe,pycma,de --reference default
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from evo.atomic import atomic_path, atomic_write_text
from evo.estimator.climber.space import ClimberSpace
from evo.fitness.scenarios import scenario_set
from evo.search.parallel import Evaluator
from evo.search.racing import Racing
from evo.search.refresh import Draws
from evo.search.registry import DEFAULT_STRATEGY, STRATEGIES

PEERS = ("tpe", "optuna-cma", "pycma", "de")
#: The default user setup: ``evo evolve`` with nothing set (hand-set seeds, default racing).
DEFAULT = "default"
DEFAULT_RACING = Racing("halving", 0.5)
FIELDS = ("strategy", "regime", "seed", "count", "duration", "evaluations", "wall_s", "best", "scores",
          "top", "validation", "heldout", "mocap", "train")
#: The sets a run's top configs are scored on: row fields, built by :meth:`JudgeSets.specs`
#: and :meth:`JudgeSets.with_train` (older files have no "train": read as empty).
JUDGED = ("validation", "heldout", "mocap", "train")


class Budget(Exception):
    """Raised inside a peer's loop when the evaluation budget is spent."""


class Tracker:
    """Scores unit vectors (or genomes) up to ``budget`` evaluations and records every score."""

    def __init__(self, space: ClimberSpace, evaluator: Evaluator, budget: int) -> None:
        self.space, self.evaluator, self.budget = space, evaluator, budget
        self.scores: list[float] = []
        self.rescored = 0                 # re-evaluations on a new training draw (refresh): spent, not scores
        self.best_genome: np.ndarray | None = None
        self.best = math.inf
        self.top: list[np.ndarray] = []   # evo strategies: the hall of fame at the end, best first

    @property
    def left(self) -> int:
        return self.budget - len(self.scores) - self.rescored

    def genomes(self, genomes: list[np.ndarray]) -> list[float]:
        """Scores of the first ``left`` genomes (the rest of a batch past the budget is not run)."""
        genomes = list(genomes)[: self.left]
        s = [r.score for r in self.evaluator.evaluate([self.space.decode(g) for g in genomes])]
        self.record(genomes, s)
        return s

    def record(self, genomes: list[np.ndarray], scores: list[float]) -> None:
        """Keep the scores in order and the best genome (the first of equal scores)."""
        for g, v in zip(genomes, scores):
            if v < self.best:
                self.best, self.best_genome = float(v), np.asarray(g, float)
            self.scores.append(float(v))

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


def hall_size(top: int) -> dict:
    """The strategy's default hall of fame (10) unless ``top`` needs a larger one (the
    results of the runs stay those of the defaults)."""
    return {"hall_of_fame": top} if top > 10 else {}


def run_evo(name: str, seed: int, t: Tracker, batch: int, top: int = 5) -> None:
    base, params = evo_variant(name)
    s = STRATEGIES[base](t.space.genes, seed=seed, key=t.space.key, **hall_size(top), **params)
    while t.left > 0:
        n = min(s.batch_size, t.left) if s.batch_sizes == "generation" else min(batch, t.left)
        g = s.ask(n)
        s.tell(g, t.genomes(g))
    t.top = [np.asarray(e.genome, float) for e in s.hall.entries[:top]]


def run_default(seed: int, t: Tracker, batch: int, top: int = 5, refresh: int = 0, spread: float = 0.0) -> None:
    """What ``evo evolve`` does with nothing set: the default strategy with the hand-set
    seeds, each generation raced (successive halving) over the training scenarios as
    :func:`evo.search.run.build_loop` races it; the budget counts every candidate asked.
    ``refresh`` > 0: ``evo evolve --refresh`` (fresh training draws every that many
    generations, :class:`evo.search.refresh.Draws`); its re-evaluations count in the budget.
    ``spread`` > 0: the stability term (``--objective positions_mae+<spread>sd``) in the
    training score; the judged scores stay the plain objective."""
    s = STRATEGIES[DEFAULT_STRATEGY](t.space.genes, seed=seed, key=t.space.key, seeds=t.space.seeds(),
                                     **hall_size(top))
    ev = t.evaluator
    draws = Draws(ev.specs, refresh)
    objective = replace(ev.objective, spread=float(spread))

    def score_on(genomes: list, specs: list) -> list[float]:
        t.rescored += len(genomes)
        return [r.score for r in ev.evaluate_on([t.space.decode(x) for x in genomes], specs, objective)]

    while t.left > 0:
        if draws.new_draw(s.generation) and t.left <= len(s.hall.entries):
            break                                  # no budget left to score the hall on the new draw
        # niche keeps no scores across generations: the hall scored before the ask gives the
        # run evo evolve gives (which scores it between the ask and the tell)
        specs = draws.before(s, score_on)
        n = min(s.batch_size, t.left) if s.batch_sizes == "generation" else min(batch, t.left)
        g = s.ask(n)
        results = ev.race([t.space.decode(x) for x in g], specs, DEFAULT_RACING, s.hall.bar, objective)
        keys, complete = [r.score for r in results], [r.complete for r in results]
        s.tell(g, keys, complete)
        t.record(g, [k if c else math.inf for k, c in zip(keys, complete)])
    t.top = [np.asarray(e.genome, float) for e in s.hall.entries[:top]]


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


def search_case(name: str, seed: int, space: ClimberSpace, evaluator: Evaluator, budget: int, batch: int,
                top: int = 5) -> Tracker:
    """One search of ``budget`` evaluations: its scores in order, best genome and top genomes
    (evo's strategies: the hall of fame's first ``top``; the others: the best alone)."""
    t = Tracker(space, evaluator, budget)
    if evo_variant(name)[0] == DEFAULT:
        run_default(seed, t, batch, top, **evo_variant(name)[1])
    elif evo_variant(name)[0] in STRATEGIES:
        run_evo(name, seed, t, batch, top)
    else:
        RUNNERS[name](seed, t, batch)
    if not t.top and t.best_genome is not None:
        t.top = [t.best_genome]
    return t


def run_case(name: str, seed: int, space: ClimberSpace, evaluator: Evaluator, budget: int, batch: int) -> list[float]:
    """Every score of one search of ``budget`` evaluations, in evaluation order."""
    return search_case(name, seed, space, evaluator, budget, batch).scores


class JudgeSets(NamedTuple):   # not a dataclass: the tests load this script without sys.modules
    """The sets a run's top configs are scored on (see the module docstring)."""

    validation: int = 3
    heldout_count: int = 3
    heldout_duration: float = 60.0
    mocap: bool = True

    def specs(self, regime: str, duration: float) -> dict[str, list]:
        out = {"validation": scenario_set("validation", regime, count=self.validation, duration=duration)
               if self.validation else [],
               "heldout": scenario_set("heldout", regime, count=self.heldout_count, duration=self.heldout_duration),
               "mocap": scenario_set("mocap") if self.mocap else []}
        return out

    def with_train(self, specs: dict[str, list], train: list) -> dict[str, list]:
        """``specs`` and the training set itself: a search with fresh draws (refresh) saw other
        scenarios too, so its training score is its top configs' on the set the others had."""
        return {"train": list(train), **specs}


def judge(space: ClimberSpace, evaluator: Evaluator, top: list[np.ndarray], sets: dict[str, list]) -> dict[str, list[float]]:
    """Each set's scores of the ``top`` genomes (an empty set: no scores)."""
    configs = [space.decode(g) for g in top]
    return {k: [r.score for r in evaluator.evaluate_on(configs, specs)] if specs and configs else []
            for k, specs in sets.items()}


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
            r["top"] = json.loads(r.get("top") or "[]")   # rows of older files have no genomes
            for k in JUDGED:
                r[k] = [float(v) for v in (r.get(k) or "").split()]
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
        w.writerow({**r, "scores": " ".join(repr(float(v)) for v in r["scores"]),
                    "top": json.dumps([[float(x) for x in g] for g in r.get("top", [])]),
                    **{k: " ".join(repr(float(v)) for v in r.get(k, [])) for k in JUDGED}})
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
            n_jobs: int, batch: int, out: Path, log=print, top: int = 5, judge_sets: JudgeSets | None = None) -> list[dict]:
    """Run every missing (strategy, regime, seed) to ``budget``, then score its top configs on
    ``judge_sets`` (None: not judged); all rows of ``out/results.csv``."""
    path = out / "results.csv"
    rows = read_rows(path)
    done = {case_key(r) for r in rows if int(r["evaluations"]) >= budget}   # with refresh: scores + re-scores
    space = ClimberSpace()
    for regime in regimes:
        specs = scenario_set("train", regime, count=count, duration=duration)
        todo = [(n, s) for s in range(seeds) for n in strategies if (n, regime, s, count, float(duration)) not in done]
        if not todo:
            continue
        sets = judge_sets.with_train(judge_sets.specs(regime, duration), specs) if judge_sets else {}
        with Evaluator(specs, n_jobs=n_jobs) as ev:
            for name, seed in todo:
                t0 = time.perf_counter()
                t = search_case(name, seed, space, ev, budget, batch, top)
                wall = round(time.perf_counter() - t0, 2)   # the search alone, not the judging
                scores = t.scores
                row = {"strategy": name, "regime": regime, "seed": seed, "count": count, "duration": float(duration),
                       "evaluations": len(scores) + t.rescored, "wall_s": wall, "best": min(scores), "scores": scores,
                       "top": [list(map(float, g)) for g in t.top], **judge(space, ev, t.top, sets)}
                rows = [r for r in rows if case_key(r) != case_key(row)] + [row]
                write_rows(path, rows)
                held = f", held-out {row['heldout'][0]:.4f}" if row.get("heldout") else ""
                log(f"  {regime} seed {seed} {name}: best {min(scores):.4f}{held} in {wall:.0f} s")
    return rows


# --- report -----------------------------------------------------------------------------

def best_at(scores: list[float], budget: int) -> float:
    return float(np.min(scores[:budget]))


def summary(rows: list[dict], strategies: list[str], regimes: list[str], budgets: list[int],
            reference: str) -> list[list]:
    """Rows of (regime, budget, strategy, runs, mean, median, q1, q3, wilcoxon p vs reference, better)."""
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
                p, better = (math.nan, "") if n == reference or reference not in best else \
                    paired_by_seed(best[reference], best[n], reference, n)
                table.append([regime, b, n, len(v), v.mean(), med, q1, q3, p, better])
    return table


def paired_by_seed(ref: dict, other: dict, ref_name: str, other_name: str) -> tuple[float, str]:
    """Wilcoxon p of two contenders' scores on the seeds both ran, and which is better by the
    median difference ("" and NaN when they share no seed or never differ)."""
    from scipy.stats import wilcoxon

    common = sorted(set(other) & set(ref))
    a = np.array([ref[s] for s in common])
    c = np.array([other[s] for s in common])
    if not len(common) or not np.any(a != c):
        return math.nan, ""
    return float(wilcoxon(a, c).pvalue), ref_name if np.median(a - c) < 0 else other_name


def pick(r: dict) -> int:
    """The validation pick of a row: the index of its top config best on validation (ties:
    the better by training score); 0 (the train pick) without validation scores."""
    v = r.get("validation") or []
    return int(np.argmin(v)) if len(v) == len(r.get("heldout") or []) and v else 0


def train_score(r: dict) -> float:
    """A run's training score: its train pick's score on the training set (judged), or, for
    rows judged before that was, its best score (the same for a search that saw no other draw)."""
    return r["train"][0] if r.get("train") else min(r["scores"])


def heldout_summary(rows: list[dict], strategies: list[str], regimes: list[str], reference: str) -> list[list]:
    """Rows of (regime, strategy, runs, train mean, held-out mean, median, q1, q3, p vs
    reference on held-out, better, mocap mean, validation pick's held-out mean and mocap mean,
    best held-out of the top configs in hindsight, then the reference's *export* against this
    rank 1: the seeds it is better on, worse on, and the Wilcoxon p) of the runs whose top
    configs were judged. The export is the validation pick, what ``evo export`` takes from a
    validated run; against the reference itself it is compared with its own rank 1."""
    table = []
    for regime in regimes:
        judged = {n: {int(r["seed"]): r for r in rows if r["strategy"] == n and r["regime"] == regime and r.get("heldout")}
                  for n in strategies}
        held = {n: {s: r["heldout"][0] for s, r in by.items()} for n, by in judged.items()}
        export = {s: r["heldout"][pick(r)] for s, r in judged.get(reference, {}).items()}
        for n in strategies:
            by = judged[n]
            if not by:
                continue
            rs = list(by.values())
            h = np.array([r["heldout"][0] for r in rs])
            q1, med, q3 = np.percentile(h, [25, 50, 75])
            p, better = (math.nan, "") if n == reference or not held.get(reference) else \
                paired_by_seed(held[reference], held[n], reference, n)
            mean = lambda xs: float(np.mean(xs)) if len(xs) else math.nan  # noqa: E731
            table.append([regime, n, len(rs), mean([train_score(r) for r in rs]), h.mean(), med, q1, q3, p, better,
                          mean([r["mocap"][0] for r in rs if r.get("mocap")]),
                          mean([r["heldout"][pick(r)] for r in rs]),
                          mean([r["mocap"][pick(r)] for r in rs if r.get("mocap")]),
                          mean([min(r["heldout"]) for r in rs]),
                          *export_against(export, held[n])])
    return table


def export_against(export: dict, other: dict) -> tuple[int, int, float]:
    """On the seeds both ran: how many the export is better on, worse on, and the Wilcoxon p
    (NaN when they share no seed or never differ)."""
    common = sorted(set(export) & set(other))
    d = np.array([export[s] - other[s] for s in common])
    p, _ = paired_by_seed(export, other, "export", "other")
    return int((d < 0).sum()), int((d > 0).sum()), p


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
        c[~np.isfinite(c)] = np.nan          # 'default': no candidate fully scored yet (raced out)
        x = np.arange(1, m + 1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # all-NaN columns before the first full score
            q1, med, q3 = np.nanpercentile(c, [25, 50, 75], axis=0)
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
    p.add_argument("--strategies", default=",".join([DEFAULT, *STRATEGIES, *PEERS]))
    p.add_argument("--reference", default=DEFAULT_STRATEGY, help=f"tested against every other (default: {DEFAULT_STRATEGY})")
    p.add_argument("--count", type=int, default=2, help="training scenarios per regime (default: 2)")
    p.add_argument("--duration", type=float, default=20.0, help="seconds per scenario (default: 20)")
    p.add_argument("--n-jobs", type=int, default=2)
    p.add_argument("--batch", type=int, default=24, help="batch of the optuna samplers and of 'any'-batch strategies")
    p.add_argument("--top", type=int, default=5,
                   help="evo strategies: judge the hall of fame's first K configs (default: 5; others: their best)")
    p.add_argument("--validation", type=int, default=3,
                   help="validation scenarios (of --duration s) that pick among the top K (default: 3; 0: none)")
    p.add_argument("--heldout-count", type=int, default=3, help="held-out scenarios per arm variant (default: 3)")
    p.add_argument("--heldout-duration", type=float, default=60.0, help="seconds per held-out scenario (default: 60)")
    p.add_argument("--no-mocap", action="store_true", help="do not score the top configs on the mocap clips")
    p.add_argument("--no-judge", action="store_true", help="score nothing but the training set (the older benchmark)")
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
    unknown = [s for s in strategies if evo_variant(s)[0] not in (*STRATEGIES, DEFAULT) and s not in PEERS]
    if (unknown and not args.report_only) or not budgets or budgets[0] < 1:
        print(f"peers: unknown strategy {unknown} (known: {', '.join([DEFAULT, *STRATEGIES, *PEERS])}) or bad budgets",
              file=sys.stderr)
        return 2
    from evo.errors import EvoError
    from evo.fitness.scenarios import REGIMES

    bad = [r for r in regimes if r not in REGIMES]
    if args.top < 1 or args.validation < 0 or args.heldout_count < 1 or not args.heldout_duration > 0:
        print("peers: --top and --heldout-count must be >= 1, --validation >= 0, --heldout-duration > 0", file=sys.stderr)
        return 2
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
            sets = None if args.no_judge else JudgeSets(args.validation, args.heldout_count, args.heldout_duration,
                                                        not args.no_mocap)
            rows = run_all(strategies, regimes, args.seeds, budgets[-1], args.count, args.duration, args.n_jobs,
                           args.batch, args.out, log=lambda m: print(m, file=sys.stderr, flush=True),
                           top=args.top, judge_sets=sets)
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
    held = heldout_summary(rows, strategies, regimes, args.reference)
    if held:
        print(f"\nheld-out positions_mae (m) of each run's best config by training score (rank 1) at its full budget: "
              f"heldout/<regime> ({args.heldout_count} per arm variant x 3 x {args.heldout_duration:g} s) and the "
              f"mocap clips; 'val pick': the top-{args.top} config best on validation ({args.validation} x "
              f"{args.duration:g} s); 'oracle': the best held-out of the top {args.top}; Wilcoxon of "
              f"{args.reference} against each on held-out; the last two columns: {args.reference}'s export (its "
              f"val pick) against each one's rank 1, paired by seed")
        fmt = lambda x: "" if isinstance(x, float) and math.isnan(x) else f"{x:.4f}"  # noqa: E731
        print(tabulate([[*r[:3], *(fmt(x) for x in r[3:8]), "" if math.isnan(r[8]) else f"{r[8]:.3g}", r[9],
                         *(fmt(x) for x in r[10:14]), f"{r[14]} ({r[15]} worse)",
                         "" if math.isnan(r[16]) else f"{r[16]:.3g}"] for r in held],
                       headers=["regime", "strategy", "runs", "train", "held-out", "median", "q1", "q3", "p", "better",
                                "mocap", "val pick held-out", "val pick mocap", "oracle held-out",
                                f"{args.reference} export ahead in", "p (export)"],
                       tablefmt="github"))
    if args.out.is_dir():
        for regime in regimes:
            plot(rows, strategies, regime, args.out / f"curves_{regime}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
