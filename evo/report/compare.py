"""Score every contender on every regime of every chosen scenario set, side by side
(thesis: "Experimental results", Appendix A; SPEC §6).

Each scenario set is simulated once, in this process, and the same scenarios go to every
contender. The work is one task per (set, regime, contender), plus one per (fixed movement
time T of the "sweep" set, contender) for the error-against-T figure; joblib's loky workers
run the tasks in parallel and the results come back in submission order, so the table is the
same whatever ``n_jobs`` is. A worker runs :func:`evo.estimator.registry.estimate` and scores the
estimates (a pure function of its arguments), for configs of any family and baselines alike.

The output is a tidy table: one row per (set, regime, contender) with the contender's kind,
the objective's score and every metric of :attr:`evo.fitness.fitness.FitnessResult.breakdown`.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from evo.errors import ScenarioError
from evo.schema import Interval, OneOf, check_fields, check_value
from evo.estimator.registry import estimate
from evo.fitness.fitness import AGGREGATE, FitnessResult, Objective, score_estimates
from evo.fitness.metrics import frame_errors, wrap_angle
from evo.fitness.scenario import REGIMES, Scenario
from evo.fitness.scenarios import scenario_set
from evo.report.contenders import Contender

#: The set of fixed-T scenarios behind the error-against-T figure; it has no regimes.
SWEEP = "sweep"
#: The columns in front of the metrics, in order.
ID_COLUMNS: tuple[str, ...] = ("set", "regime", "contender", "kind", "evolved_for", "evolved_from",
                               "objective", "score", "scenarios", "frames")


@dataclass(frozen=True)
class CompareSettings:
    """What a comparison scores on.

    Attributes:
        sets: scenario set names (any name :func:`evo.fitness.scenarios.scenario_set` knows, but not "sweep").
        regimes: regime names (see :data:`evo.fitness.scenario.REGIMES`).
        count: scenarios per regime and variant (see ``scenario_set``).
        duration: seconds per scenario.
        dt: frame interval in seconds.
        objective: the score's objective name ("positions_mae", "tip_mae", ...).
        aggregate: how group scores combine ("mean", "worst", "pooled").
        sweep: also score the fixed-T sweep (the error-against-T figure and H1).
        sweep_count: scenarios per T in the sweep (default: ``count``).
        distribution: the (set, regime) whose per-frame errors are kept for the distribution
            figures (default: the first set, regime "all" if compared, else the last regime).
        n_jobs: joblib workers.
        logs_dir: the folder of registered sessions of the "logs" set.
    """

    sets: tuple[str, ...] = ("heldout",)
    regimes: tuple[str, ...] = tuple(REGIMES)
    count: int = 3
    duration: float = 60.0
    dt: float = 0.03
    objective: str = "positions_mae"
    aggregate: str = "mean"
    sweep: bool = True
    sweep_count: int | None = None
    distribution: tuple[str, str] | None = None
    n_jobs: int = 2
    logs_dir: str | None = None

    def __post_init__(self) -> None:
        if not self.sets:
            raise ScenarioError("a comparison needs at least one scenario set")
        if not self.regimes:
            raise ScenarioError("a comparison needs at least one regime")
        for r in self.regimes:
            check_value(r, OneOf(tuple(REGIMES)), "regime", ScenarioError)
        if SWEEP in self.sets:
            raise ScenarioError("'sweep' is not a --scenarios set: it has no regimes and is always scored "
                                "for the error-against-T figure (unless --no-sweep)")
        check_fields({"aggregate": self.aggregate, "n_jobs": self.n_jobs},
                     {"aggregate": AGGREGATE, "n_jobs": Interval(-64, 4096, integer=True)}, error=ScenarioError)
        if self.n_jobs == 0:
            raise ScenarioError("n_jobs must not be 0")
        Objective.parse(self.objective)
        if self.distribution is not None:
            s, r = self.distribution
            if s not in self.sets or r not in self.regimes:
                raise ScenarioError(f"the distribution figures' set/regime {s}/{r} is not among the compared "
                                    f"sets ({', '.join(self.sets)}) and regimes ({', '.join(self.regimes)})")

    @property
    def distribution_key(self) -> tuple[str, str]:
        if self.distribution is not None:
            return self.distribution
        return (self.sets[0], "all" if "all" in self.regimes else self.regimes[-1])


@dataclass(frozen=True, eq=False)
class Errors:
    """Per-frame errors of one contender on the distribution set, all scenarios stacked.

    Attributes:
        angles: signed angle errors (N, 7), estimate minus truth wrapped to (-π, π], rad.
        ends: end-point distances (N, 3) for elbow, wrist and tip, m.
    """

    angles: np.ndarray
    ends: np.ndarray


@dataclass(eq=False)
class Comparison:
    """The result of :func:`compare`.

    Attributes:
        table: the tidy table, one row per (set, regime, contender).
        sweep: the sweep's tidy table, one row per (T, contender), with a float column "T"; None without a sweep.
        errors: per contender, its :class:`Errors` on :attr:`distribution_key`.
        contenders: what was compared, in table order.
        settings: what it was compared on.
        elapsed_s: wall time of the scoring, seconds.
        sizes: (scenarios, frames) of every (set, regime) scored.
    """

    table: pd.DataFrame
    sweep: pd.DataFrame | None
    errors: dict[str, Errors]
    contenders: list[Contender]
    settings: CompareSettings
    elapsed_s: float = 0.0
    sizes: dict[tuple[str, str], tuple[int, int]] = field(default_factory=dict)

    @property
    def distribution_key(self) -> tuple[str, str]:
        """The (set, regime) of :attr:`errors` (a set scored once stands under one regime)."""
        return _distribution_key(self.settings, self.sizes)


def _distribution_key(settings: CompareSettings, keys) -> tuple[str, str]:
    return settings.distribution_key if settings.distribution_key in keys else next(iter(keys))


def scenario_specs(settings: CompareSettings) -> dict[tuple[str, str], list]:
    """The specs of every (set, regime), checked before anything is simulated.

    Unknown set names and regimes raise the :class:`ScenarioError` of ``scenario_set``.
    """
    out: dict[tuple[str, str], list] = {}
    for s in settings.sets:
        per = {r: scenario_set(s, r, count=settings.count, duration=settings.duration, dt=settings.dt,
                               folder=settings.logs_dir if s == "logs" else None)
               for r in settings.regimes}
        labels = {tuple(x.label for x in v) for v in per.values()}
        if len(per) > 1 and len(labels) == 1:
            # A set that ignores the regime (recorded motions, say) is scored once, under "all".
            r = "all" if "all" in per else settings.regimes[0]
            out[(s, r)] = per[r]
        else:
            out.update({(s, r): v for r, v in per.items()})
    return out


def _group_time(group: str, specs: Sequence) -> float:
    """The movement time of a sweep group: its specs' ``movement_time``, else the "T0.25" label."""
    t = getattr(specs[0], "movement_time", None)
    if t is not None:
        return float(t)
    m = re.fullmatch(r"T([0-9.]+)", group)
    if not m:
        raise ScenarioError(f"sweep group {group!r} has no movement time")
    return float(m.group(1))


def sweep_specs(settings: CompareSettings) -> dict[float, list]:
    """The sweep's specs grouped by fixed movement time T (seconds), T ascending."""
    specs = scenario_set(SWEEP, "all", count=settings.sweep_count or settings.count,
                         duration=settings.duration, dt=settings.dt)
    groups: dict[str, list] = {}
    for s in specs:
        groups.setdefault(s.group, []).append(s)
    return dict(sorted((_group_time(g, v), v) for g, v in groups.items()))


def evaluate(target: Any, scenarios: Sequence[Scenario], objective: Objective,
             aggregate: str, keep: bool = False) -> tuple[FitnessResult, list[np.ndarray] | None]:
    """One task: score a config or a baseline on scenarios (what a worker runs; pure).

    Args:
        target: a configuration of any estimator family (a baseline is one, too).
        scenarios: simulated scenarios.
        objective: the score's objective.
        aggregate: how group scores combine.
        keep: also return the estimates (one (N, 7) array per scenario), for the distribution figures.
    """
    # The same two steps as ``score``, keeping the estimates in between.
    est = [estimate(target, sc) for sc in scenarios]
    return score_estimates(scenarios, est, objective, aggregate, aligned=True), (est if keep else None)


def stacked_errors(scenarios: Sequence[Scenario], estimates: Sequence[np.ndarray]) -> Errors:
    """Signed wrapped angle errors and end-point distances of every frame of every scenario."""
    angles, ends = [], []
    for sc, est in zip(scenarios, estimates):
        angles.append(wrap_angle(est - sc.frames.angles))
        ends.append(frame_errors(sc.frames.angles, est, sc.geometry)[1])
    return Errors(np.vstack(angles), np.vstack(ends))


def _row(set_name: str, regime: str, c: Contender, objective: Objective, res: FitnessResult,
         scenarios: Sequence[Scenario]) -> dict:
    return {"set": set_name, "regime": regime, "contender": c.name, "kind": c.kind,
            "evolved_for": c.evolved_for or "", "evolved_from": c.evolved_from or "",
            "objective": objective.name, "score": res.score, "scenarios": len(scenarios),
            "frames": sum(len(s) for s in scenarios), **res.breakdown}


def compare(contenders: Sequence[Contender], settings: CompareSettings = CompareSettings(),
            log: Callable[[str], None] | None = None) -> Comparison:
    """Score every contender on every (set, regime), and on the sweep.

    Args:
        contenders: what to compare (see :func:`evo.report.contenders.gather`).
        settings: what to compare on.
        log: called with one line of progress now and then (e.g. ``print``).
    """
    say = log or (lambda _msg: None)
    if not contenders:
        raise ScenarioError("nothing to compare")
    objective = Objective.parse(settings.objective)
    specs = scenario_specs(settings)
    sweep = sweep_specs(settings) if settings.sweep else {}
    t0 = time.perf_counter()
    # Simulate each set once; every contender gets the same scenarios.
    scenarios = {k: [s.simulate() for s in v] for k, v in specs.items()}
    sweep_sc = {T: [s.simulate() for s in v] for T, v in sweep.items()}
    sizes = {k: (len(v), sum(len(s) for s in v)) for k, v in scenarios.items()}
    keep_key = _distribution_key(settings, scenarios)

    def scen(key: tuple) -> list[Scenario]:
        return sweep_sc[key[1]] if key[0] == SWEEP else scenarios[key]

    tasks = [(k, c) for k in scenarios for c in contenders] + [((SWEEP, T), c) for T in sweep_sc for c in contenders]
    frames = sum(sum(len(s) for s in scen(k)) for k, c in tasks if c.kind != "baseline" or c.baseline != "zeros")
    say(f"scoring {len(contenders)} contenders: {len(tasks)} tasks, {frames} estimator frames, "
        f"{settings.n_jobs} workers")

    # Ordered results: joblib's default return_as="list" keeps submission order (joblib.Parallel docs).
    results = Parallel(n_jobs=settings.n_jobs, backend="loky")(
        delayed(evaluate)(c.target, scen(k), objective, settings.aggregate, keep=(k == keep_key))
        for k, c in tasks)

    rows, sweep_rows, errors = [], [], {}
    for (key, c), (res, est) in zip(tasks, results):
        if key[0] == SWEEP:
            T = key[1]
            row = _row(SWEEP, f"T{T:g}", c, objective, res, sweep_sc[T])
            sweep_rows.append({**row, "T": T})
            continue
        rows.append(_row(*key, c, objective, res, scenarios[key]))
        if est is not None:
            errors[c.name] = stacked_errors(scenarios[key], est)
    elapsed = time.perf_counter() - t0
    say(f"scored in {elapsed:.1f} s")
    table = pd.DataFrame(rows)
    sweep_table = pd.DataFrame(sweep_rows) if sweep_rows else None
    return Comparison(table=table, sweep=sweep_table, errors=errors, contenders=list(contenders),
                      settings=settings, elapsed_s=elapsed, sizes=sizes)


def score_pivot(table: pd.DataFrame, value: str = "score") -> pd.DataFrame:
    """Contenders down, "set/regime" across: one value (default the objective's score)."""
    t = table.assign(where=table["set"] + "/" + table["regime"])
    order = list(dict.fromkeys(t["where"]))
    p = t.pivot(index="contender", columns="where", values=value)[order]
    return p.reindex(list(dict.fromkeys(t["contender"])))


def raw_aligned_pivot(table: pd.DataFrame, metric: str = "positions_mae") -> pd.DataFrame:
    """Contenders down; per "set/regime" a column pair: the raw metric and its
    heading-aligned counterpart (evo.fitness.aligned), e.g. positions_mae and aligned_positions_mae."""
    aligned = f"aligned_{metric}"
    t = table.assign(where=table["set"] + "/" + table["regime"])
    order = list(dict.fromkeys(t["where"]))
    raw = t.pivot(index="contender", columns="where", values=metric)[order]
    al = t.pivot(index="contender", columns="where", values=aligned)[order]
    out = pd.concat({"raw": raw, "aligned": al}, axis=1).swaplevel(axis=1)
    out = out[[(w, k) for w in order for k in ("raw", "aligned")]]
    out.columns = [f"{w} {k}" for w, k in out.columns]
    return out.reindex(list(dict.fromkeys(t["contender"])))

