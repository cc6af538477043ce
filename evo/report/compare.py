"""Score every contender on every regime of every chosen scenario set, side by side
(thesis: "Experimental results", Appendix A; SPEC §6).

Each scenario set is simulated once, in this process, and the same scenarios go to every
contender. The work is one task per (set, regime, contender), plus one per (fixed movement
time T of the "sweep" set, contender) for the error-against-T figure; joblib's loky workers
run the tasks in parallel and the results come back in submission order, so the table is the
same whatever ``n_jobs`` is. A worker runs :func:`evo.estimator.registry.estimate` and scores the
estimates (a pure function of its arguments), for configs of any family and baselines alike.

The output is a tidy table: one row per (set, regime, contender) with the contender's kind,
the objective's score, every metric of :attr:`evo.fitness.fitness.FitnessResult.breakdown` and
the heading drift (:mod:`evo.report.drift`, issue 13); on streams that fill two minutes
(heldout-long) the error per minute after the calibration hold, and on streams that start with
a hold the raw figures without it (:func:`evo.fitness.minutes.long_columns`, issue 24; other
sets' rows have neither). A contender that cannot run on a set (a
config with a gyro term on a set without gyros refuses it with a ValueError naming the gyro)
gets a row of NaN with the reason in ``note``, and the comparison goes on.

Over 300 lines because the settings, the worker's task and the table it fills change together
(a new column is a field of the task and of the row); the maths lives in evo.fitness and
:mod:`evo.report.drift`.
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
from evo.fitness.aligned import KINDS
from evo.fitness.metrics import frame_errors, wrap_angle
from evo.fitness.minutes import long_columns
from evo.fitness.scenario import REGIMES, Scenario
from evo.fitness.scenarios import scenario_set, split_set
from evo.report.contenders import Contender
from evo.report.drift import HeadingError, heading_drift, heading_error, mean_drift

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
        drift: the set whose first scenario per regime the heading-drift figure shows
            (default: the first ``+gyro`` set compared, else the first set).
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
    drift: str | None = None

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
        if self.drift is not None and self.drift not in self.sets:
            raise ScenarioError(f"the heading-drift figure's set {self.drift!r} is not among the compared "
                                f"sets ({', '.join(self.sets)})")

    @property
    def drift_set(self) -> str:
        """The set of the heading-drift figure: ``drift``, else the first ``+gyro`` set, else the first."""
        if self.drift is not None:
            return self.drift
        return next((s for s in self.sets if split_set(s)[1]), self.sets[0])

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
        unavailable: (set, regime, contender) -> why the contender could not run there
            (the set "sweep" with regime "T<T>" for the sweep); its row's numbers are NaN.
        traces: per (set, regime), per contender, the heading error over time of the first
            scenario (for the heading-drift figure).
        trace_labels: per (set, regime), the label of that scenario.
    """

    table: pd.DataFrame
    sweep: pd.DataFrame | None
    errors: dict[str, Errors]
    contenders: list[Contender]
    settings: CompareSettings
    elapsed_s: float = 0.0
    sizes: dict[tuple[str, str], tuple[int, int]] = field(default_factory=dict)
    unavailable: dict[tuple[str, str, str], str] = field(default_factory=dict)
    traces: dict[tuple[str, str], dict[str, HeadingError]] = field(default_factory=dict)
    trace_labels: dict[tuple[str, str], str] = field(default_factory=dict)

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


@dataclass(frozen=True, eq=False)
class TaskResult:
    """What one (set, regime, contender) task gives back (see :func:`evaluate_task`).

    Attributes:
        result: the fitness result, None when the contender could not run on the set.
        drift: the heading-drift columns (:func:`evo.report.drift.mean_drift`), empty when unavailable.
        estimates: the estimates when asked for (the distribution figures), else None.
        trace: the heading error over time of the first scenario, when asked for.
        reason: why the contender could not run (None when it ran).
        long: the per-minute and without-hold columns (:func:`evo.fitness.minutes.long_columns`).
    """

    result: FitnessResult | None
    drift: dict[str, float]
    estimates: list[np.ndarray] | None = None
    trace: HeadingError | None = None
    reason: str | None = None
    long: dict[str, float] = field(default_factory=dict)


def _needs_gyro(exc: ValueError, scenarios: Sequence[Scenario]) -> bool:
    """Whether a refusal is a gyro config's on a stream without gyros (evo.estimator.family.require_gyro);
    any other ValueError is a fault and is raised."""
    no_gyro = any(getattr(sc.frames, "gyro", None) is None for sc in scenarios)
    return no_gyro and "gyro" in str(exc).lower()


def evaluate_task(target: Any, scenarios: Sequence[Scenario], objective: Objective, aggregate: str,
                  keep: bool = False, trace: bool = False) -> TaskResult:
    """One task of a comparison (what a worker runs; pure): the scores of :func:`evaluate`, the
    heading drift of every scenario averaged, and, if asked, the estimates and the first
    scenario's heading error over time. A gyro config on a set without gyros gives an
    unavailable result with the estimator's reason instead of an error."""
    try:
        est = [estimate(target, sc) for sc in scenarios]
    except ValueError as exc:
        if not _needs_gyro(exc, scenarios):
            raise
        return TaskResult(result=None, drift={}, reason=str(exc))
    res = score_estimates(scenarios, est, objective, aggregate, aligned=True)
    errs = [heading_error(sc.frames.t, sc.frames.angles, e, sc.geometry) for sc, e in zip(scenarios, est)]
    return TaskResult(result=res, drift=mean_drift([heading_drift(e) for e in errs]),
                      estimates=est if keep else None, trace=errs[0] if trace else None,
                      long=long_columns(scenarios, est))


def stacked_errors(scenarios: Sequence[Scenario], estimates: Sequence[np.ndarray]) -> Errors:
    """Signed wrapped angle errors and end-point distances of every frame of every scenario."""
    angles, ends = [], []
    for sc, est in zip(scenarios, estimates):
        angles.append(wrap_angle(est - sc.frames.angles))
        ends.append(frame_errors(sc.frames.angles, est, sc.geometry)[1])
    return Errors(np.vstack(angles), np.vstack(ends))


def _row(set_name: str, regime: str, c: Contender, objective: Objective, task: TaskResult,
         scenarios: Sequence[Scenario]) -> dict:
    """A table row; an unavailable task's metrics are left out (NaN in the table) and its reason is the note."""
    res = task.result
    return {"set": set_name, "regime": regime, "contender": c.name, "kind": c.kind,
            "evolved_for": c.evolved_for or "", "evolved_from": c.evolved_from or "",
            "objective": objective.name, "score": res.score if res is not None else float("nan"),
            "scenarios": len(scenarios), "frames": sum(len(s) for s in scenarios), "note": task.reason or "",
            **(res.breakdown if res is not None else {}), **task.drift, **task.long}


def _table(rows: list[dict]) -> pd.DataFrame:
    """Rows to a table whose metric columns follow the first available row's order (rows of
    unavailable tasks lack them, and pandas would otherwise order columns by first appearance)."""
    t = pd.DataFrame(rows)
    full = next((r for r in rows if not r["note"]), rows[0])
    return t[list(full) + [c for c in t.columns if c not in full]]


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
        delayed(evaluate_task)(c.target, scen(k), objective, settings.aggregate, keep=(k == keep_key),
                               trace=k[0] != SWEEP)
        for k, c in tasks)

    rows, sweep_rows, errors = [], [], {}
    unavailable: dict[tuple[str, str, str], str] = {}
    traces: dict[tuple[str, str], dict[str, HeadingError]] = {}
    for (key, c), task in zip(tasks, results):
        if key[0] == SWEEP:
            T = key[1]
            row = _row(SWEEP, f"T{T:g}", c, objective, task, sweep_sc[T])
            sweep_rows.append({**row, "T": T})
            if task.reason:
                unavailable[(SWEEP, f"T{T:g}", c.name)] = task.reason
            continue
        rows.append(_row(*key, c, objective, task, scenarios[key]))
        if task.reason:
            unavailable[(*key, c.name)] = task.reason
        if task.estimates is not None:
            errors[c.name] = stacked_errors(scenarios[key], task.estimates)
        if task.trace is not None:
            traces.setdefault(key, {})[c.name] = task.trace
    elapsed = time.perf_counter() - t0
    say(f"scored in {elapsed:.1f} s")
    if unavailable:
        say(f"{len(unavailable)} task(s) n/a (the contender cannot run on that set; see the report)")
    table = _table(rows)
    sweep_table = _table(sweep_rows) if sweep_rows else None
    return Comparison(table=table, sweep=sweep_table, errors=errors, contenders=list(contenders),
                      settings=settings, elapsed_s=elapsed, sizes=sizes, unavailable=unavailable,
                      traces=traces, trace_labels={k: v[0].spec.label for k, v in scenarios.items()})


def score_pivot(table: pd.DataFrame, value: str = "score") -> pd.DataFrame:
    """Contenders down, "set/regime" across: one value (default the objective's score)."""
    t = table.assign(where=table["set"] + "/" + table["regime"])
    order = list(dict.fromkeys(t["where"]))
    p = t.pivot(index="contender", columns="where", values=value)[order]
    return p.reindex(list(dict.fromkeys(t["contender"])))


def aligned_metric(metric: str, kind: str) -> str:
    """The heading-aligned counterpart of a raw end-point metric under one alignment
    (:data:`evo.fitness.aligned.KINDS`): ("positions_mae", "stream") → "stream_aligned_positions_mae";
    per frame, the old name "aligned_positions_mae"."""
    if kind not in KINDS:
        raise ValueError(f"unknown alignment {kind!r}; known: {', '.join(KINDS)}")
    return f"aligned_{metric}" if kind == "frame" else f"{kind}_aligned_{metric}"


def raw_aligned_pivot(table: pd.DataFrame, metric: str = "positions_mae",
                      kinds: tuple[str, ...] = ("stream",)) -> pd.DataFrame:
    """Contenders down; per "set/regime" the raw metric and its heading-aligned counterparts
    (evo.fitness.aligned) under each alignment of ``kinds``, columns "<set/regime> raw",
    "<set/regime> stream", ... By default the one turn per stream: the observable error."""
    t = table.assign(where=table["set"] + "/" + table["regime"])
    order = list(dict.fromkeys(t["where"]))
    labels = ("raw", *kinds)
    parts = {"raw": t.pivot(index="contender", columns="where", values=metric)[order]}
    for kind in kinds:
        parts[kind] = t.pivot(index="contender", columns="where", values=aligned_metric(metric, kind))[order]
    out = pd.concat(parts, axis=1).swaplevel(axis=1)
    out = out[[(w, k) for w in order for k in labels]]
    out.columns = [f"{w} {k}" for w, k in out.columns]
    return out.reindex(list(dict.fromkeys(t["contender"])))

