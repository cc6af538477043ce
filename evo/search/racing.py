"""Racing: stop scoring a candidate once it can no longer matter (issue 12; thesis: "Finding
optimal algorithm settings" — the fitness is the estimator's error over fixed scenarios;
docs/search.md "Racing").

A generation's candidates are scored a *rung* at a time. Rung r holds the r-th training
scenario of every group (regime), in the run's order, so every rung covers every regime and
after rung r each group's scored scenarios are its first r, a prefix of its order. After each
rung but the last a declared rule decides which candidates go on:

- ``"halving"`` (successive halving over scenario rungs, as Hyperband and Optuna's
  ``SuccessiveHalvingPruner`` do over training steps): the better ``keep`` fraction by the
  partial objective (the objective over the scenarios scored so far) goes on, at least
  :data:`MIN_KEEP` (ties: the earlier candidate). Not exact: it trades certainty for frames.
- ``"bound"`` (exact for the hall of fame): every error term is non-negative, so the sums
  over the scenarios scored so far, divided by the *full* frame counts, bound the final score
  from below (:func:`lower_bound`; for mae and mse, raw or aligned, and every aggregate,
  since mean, max and pooled mean are monotone in each term: the issue's caveat that squared
  or pooled objectives and ``worst`` have no exact bound does not hold here). A candidate stops once its
  bound exceeds the hall of fame's entry bar (the score of its last entry, once it is full):
  it could not have entered the hall.

Whatever the rule, a candidate scored on every rung gets exactly the result an unraced
evaluation gives (the same sums combined in the same order, :func:`result_from_sums`). A
stopped one is told to the strategy with a ranking key as its score, the order Optuna's TPE
gives pruned trials (``optuna/samplers/_tpe/sampler.py``, ``_get_pruned_trial_score``:
complete trials first, then pruned ones by the step they reached, deepest first, then by
their last intermediate value): the key of a candidate stopped after rung r is the largest
key of those that went further, plus its partial objective. Only complete candidates enter
the hall of fame (:meth:`evo.search.base.Strategy.tell`). Decisions depend only on the
candidates' sums and the hall's bar, so they are the same for every ``n_jobs``, backend and
resume.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

from evo.errors import ConfigError
import numpy as np

from evo.fitness.aligned import ALIGNED_QUANTITIES, AlignedSums
from evo.fitness.fitness import FitnessResult, Objective, ScenarioSums, result_from_sums
from evo.fitness.metrics import QUANTITIES, ErrorSums
from evo.schema import Interval, OneOf, check_fields

RULES: tuple[str, ...] = ("off", "halving", "bound")
RACING_CONSTRAINTS = {"racing": OneOf(RULES), "racing_keep": Interval(0.0, 1.0, lo_open=True)}
#: Halving keeps at least this many candidates per rung (the GA's two elites need two).
MIN_KEEP = 2

#: Scores candidates on scenarios: tasks (candidate, spec indices) -> one sums list per task.
ScoreTasks = Callable[[list[tuple[int, list[int]]]], list[list[ScenarioSums]]]


@dataclass(frozen=True)
class Racing:
    """A racing rule (see the module docstring) and its parameter.

    Attributes:
        rule: "off", "halving" or "bound".
        keep: halving only: the fraction of candidates that goes on after each rung.
    """

    rule: str = "off"
    keep: float = 0.5

    def __post_init__(self) -> None:
        check_fields({"racing": self.rule, "racing_keep": self.keep}, RACING_CONSTRAINTS)

    @property
    def on(self) -> bool:
        return self.rule != "off"


def check_bound(racing: Racing, objective: Objective) -> None:
    """The exact bound holds for means of non-negative terms; a stability term (a standard
    deviation, which a scenario not scored yet can lower) has none: one error."""
    if racing.rule == "bound" and objective.spread:
        raise ConfigError(f"--racing bound has no exact bound for an objective with a stability term "
                          f"({objective.name}); use --racing halving or off")


def rungs(groups: Sequence[str]) -> list[list[int]]:
    """Spec indices per rung: rung r holds the r-th scenario of every group, in spec order."""
    seen: dict[str, int] = {}
    out: list[list[int]] = []
    for i, g in enumerate(groups):
        r = seen.get(g, 0)
        seen[g] = r + 1
        if r == len(out):
            out.append([])
        out[r].append(i)
    return out


def _zero(label: str, group: str, frames: int, aligned: bool) -> ScenarioSums:
    n, m = len(QUANTITIES), len(ALIGNED_QUANTITIES)
    al = AlignedSums(np.zeros(m), np.zeros(m), frames) if aligned else None
    return ScenarioSums(label, group, ErrorSums(np.zeros(n), np.zeros(n), frames), al)


def lower_bound(seen: dict[int, ScenarioSums], labels: Sequence[str], groups: Sequence[str],
                frames: Sequence[int], objective: Objective, aggregate: str) -> float:
    """A lower bound of the final score from the sums of the scenarios scored so far: the
    final score's own arithmetic (:func:`result_from_sums`, in spec order) with zero sums for
    the scenarios not scored yet. Every operation in it (sums of non-negative terms, division
    by the full frame counts, mean, max) is monotone in floating point too, so the bound is
    never above the final score, to the last bit.

    Args:
        seen: spec index -> sums of the scenarios scored so far.
        labels, groups, frames: every training scenario's label, group and number of frames.
        objective, aggregate: the run's.
    """
    full = [seen[k] if k in seen else _zero(labels[k], groups[k], int(frames[k]), objective.aligned)
            for k in range(len(labels))]
    return result_from_sums(full, objective, aggregate, objective.aligned).score


@dataclass
class _Candidate:
    index: int
    sums: dict[int, ScenarioSums]
    depth: int = 0
    result: FitnessResult | None = None  # on the scenarios scored so far
    bound: float = math.nan

    @property
    def partial(self) -> float:
        return self.result.score if self.result is not None else math.nan


def race(n: int, spec_labels: Sequence[str], spec_groups: Sequence[str], spec_frames: Sequence[int],
         score_tasks: ScoreTasks,
         objective: Objective, aggregate: str, racing: Racing, bar: float = math.inf) -> list[FitnessResult]:
    """Score ``n`` candidates a rung at a time under ``racing``.

    Args:
        n: how many candidates (``score_tasks`` knows them by index).
        spec_labels, spec_groups, spec_frames: each training scenario's label, group and
            number of frames.
        score_tasks: scores (candidate, spec indices) tasks, e.g. in parallel.
        objective, aggregate: the run's.
        racing: the rule.
        bar: the ``bound`` rule's threshold (the hall of fame's entry bar; inf: none).

    Returns:
        One result per candidate, in order (complete ones exactly as unraced).
    """
    if not racing.on:
        raise ConfigError("race() needs a racing rule other than 'off'")
    check_bound(racing, objective)
    steps = rungs(spec_groups)
    aligned = objective.aligned
    cands = [_Candidate(i, {}) for i in range(n)]
    alive = list(cands)
    for r, step in enumerate(steps):
        done = score_tasks([(c.index, step) for c in alive])
        for c, sums in zip(alive, done):
            c.sums.update(zip(step, sums))
            c.depth = r + 1
            c.result = result_from_sums([c.sums[k] for k in sorted(c.sums)], objective, aggregate, aligned)
            c.bound = lower_bound(c.sums, spec_labels, spec_groups, spec_frames, objective, aggregate)
        if r == len(steps) - 1:
            break
        if racing.rule == "halving":
            k = max(MIN_KEEP, math.ceil(racing.keep * len(alive)))
            alive = sorted(sorted(alive, key=lambda c: (_finite(c.partial), c.index))[:k], key=lambda c: c.index)
        else:
            alive = [c for c in alive if not c.bound > bar]
        if not alive:
            break
    return _results(cands, len(steps))


def _finite(v: float) -> float:
    return math.inf if math.isnan(v) else v


def _results(cands: list[_Candidate], total_rungs: int) -> list[FitnessResult]:
    """Each candidate's result of the scenarios it was scored on; a stopped one's score is its
    ranking key (the largest key of those that went further, plus its partial objective)."""
    out: dict[int, FitnessResult] = {}
    ceiling = -math.inf
    for depth in range(total_rungs, 0, -1):
        keys = []
        for c in (c for c in cands if c.depth == depth):
            assert c.result is not None
            complete = depth == total_rungs
            key = c.result.score if complete else max(ceiling, 0.0) + _finite(c.partial)
            keys.append(key)
            out[c.index] = replace(c.result, score=key, complete=complete, rungs=depth, partial=c.partial,
                                   bound=c.bound)
        if keys:
            ceiling = max(ceiling, max(_finite(v) for v in keys))
    return [out[c.index] for c in cands]


__all__ = ["RULES", "RACING_CONSTRAINTS", "MIN_KEEP", "Racing", "check_bound", "rungs", "lower_bound", "race"]
