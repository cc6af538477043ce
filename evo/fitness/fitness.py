"""The fitness function: a configuration's error over a list of scenarios (thesis:
"Finding optimal algorithm settings"; SPEC §6).

Each scenario is simulated once and reused for every configuration. The score is a
declared objective (a quantity and a statistic of :mod:`evo.fitness.metrics`; by default
the mean absolute position error over elbow, wrist and tip, in metres), computed per group
of scenarios (a regime, or a fixed T) and aggregated over groups: "mean" (default),
"worst" (the largest group score) or "pooled" (all frames together). Lower is better.

:func:`score` is a pure function of (config, scenarios, objective, aggregate): it is what
parallel workers run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np

from evo.errors import ConfigError
from evo.schema import Interval, OneOf, check_value
from evo.estimator.registry import estimate
from evo.fitness.aligned import ALIGNED_QUANTITIES, WINDOW_S, AlignedSums, aligned_error_sums, canonical_quantity
from evo.fitness.metrics import QUANTITIES, STATISTICS, ErrorSums, error_sums
from evo.fitness.scenario import Scenario, ScenarioSpec

AGGREGATES: tuple[str, ...] = ("mean", "worst", "pooled")
#: The one declaration of a valid aggregate (run settings, the evaluator, compare use it too).
AGGREGATE = OneOf(AGGREGATES)
#: The stability term's weight λ (an objective's ``spread``).
SPREAD = Interval(0.0, 100.0)


@dataclass(frozen=True)
class Objective:
    """What the score measures: ``quantity`` (see :data:`QUANTITIES`, or the heading-aligned
    :data:`evo.fitness.aligned.ALIGNED_QUANTITIES`: per stream, per window of
    :data:`evo.fitness.aligned.WINDOW_S` or per frame) and ``statistic`` (mae, mse). The
    per-frame ones may be spelled ``frame_aligned_*``; they are kept under their old names
    (``aligned_*``), which committed run settings use.

    ``spread`` (λ >= 0, spelled ``positions_mae+0.5sd``) is the stability term of issue 28: the
    score becomes the aggregate plus λ times the standard deviation (population, ddof 0) of
    the per-scenario objective values, so of two configs with the same mean the one steadier
    across scenarios wins. Not a mean of non-negative terms: racing's exact bound refuses it."""

    quantity: str = "positions"
    statistic: str = "mae"
    spread: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.quantity, str):  # frame_aligned_* is aligned_*
            object.__setattr__(self, "quantity", canonical_quantity(self.quantity))
        check_value(self.quantity, OneOf((*QUANTITIES, *ALIGNED_QUANTITIES)), "objective quantity")
        check_value(self.statistic, OneOf(STATISTICS), "objective statistic")
        check_value(self.spread, SPREAD, "objective spread")

    @property
    def name(self) -> str:
        base = f"{self.quantity}_{self.statistic}"
        return f"{base}+{self.spread:g}sd" if self.spread else base

    @property
    def aligned(self) -> bool:
        """Whether the objective is a heading-aligned quantity."""
        return self.quantity in ALIGNED_QUANTITIES

    @staticmethod
    def parse(text: str) -> "Objective":
        """"positions_mae", "tip_mse", "a2_mae", ..., with a stability term "positions_mae+0.5sd"."""
        head, plus, term = text.partition("+")
        spread = 0.0
        if plus:
            try:
                if not term.endswith("sd"):
                    raise ValueError
                spread = float(term[:-2])
            except ValueError:
                raise ConfigError(f"objective {text!r}: a stability term is +LAMBDA sd (e.g. positions_mae+0.5sd), "
                                  f"got +{term}") from None
        quantity, _, statistic = head.rpartition("_")
        if not quantity:
            raise ConfigError(f"objective must look like QUANTITY_STATISTIC (e.g. positions_mae), got {text!r}")
        return Objective(quantity, statistic, spread)


@dataclass(frozen=True, eq=False)
class FitnessResult:
    """A score and what it is made of.

    Attributes:
        score: the aggregated objective (lower is better).
        breakdown: every metric over all frames pooled, as {"<quantity>_<statistic>": value}.
        groups: the objective per group (regime or T).
        scenarios: the objective per scenario label.
        complete: False for a candidate racing stopped early (:mod:`evo.search.racing`): its
            ``score`` is then a ranking key, and breakdown, groups and scenarios cover only
            the scenarios it was scored on.
        rungs: the racing rungs it was scored on (0: not raced).
        partial: the objective over those scenarios (NaN: not raced).
        bound: the lower bound of its full score those scenarios give (NaN: not raced).
    """

    score: float
    breakdown: dict[str, float] = field(default_factory=dict)
    groups: dict[str, float] = field(default_factory=dict)
    scenarios: dict[str, float] = field(default_factory=dict)
    complete: bool = True
    rungs: int = 0
    partial: float = math.nan
    bound: float = math.nan


def _aggregate(values: Iterable[float], how: str) -> float:
    v = list(values)
    return float(max(v)) if how == "worst" else float(np.mean(v))


@dataclass(frozen=True, eq=False)
class ScenarioSums:
    """One scenario's error sums (raw, and heading-aligned when asked for): what results
    are made of. Sums of several scenarios combine exactly (:func:`result_from_sums`), which
    is what lets racing (:mod:`evo.search.racing`) score a candidate a few scenarios at a time."""

    label: str
    group: str
    raw: ErrorSums
    aligned: AlignedSums | None = None


def scenario_sums(scenario: Scenario, est: np.ndarray, aligned: bool = False,
                  window: float = WINDOW_S) -> ScenarioSums:
    """The sums of one estimate (an (N, 7) array) against one scenario's truth (the
    per-window alignment in windows of ``window`` seconds of the scenario's frame times)."""
    f = scenario.frames
    sums = error_sums(f.angles, est, scenario.geometry)
    al = aligned_error_sums(f.angles, est, scenario.geometry, f.t, window) if aligned else None
    return ScenarioSums(scenario.spec.label, scenario.spec.group, sums, al)


def result_from_sums(sums: Sequence[ScenarioSums], objective: Objective = Objective(), aggregate: str = "mean",
                     aligned: bool = False) -> FitnessResult:
    """The result of per-scenario sums, combined in the order given (the same order gives
    the same bits)."""
    check_value(aggregate, AGGREGATE, "aggregate")
    with_aligned = aligned or objective.aligned
    per: dict[str, ErrorSums] = {}
    groups: dict[str, ErrorSums] = {}
    al_per: dict[str, AlignedSums] = {}
    al_groups: dict[str, AlignedSums] = {}
    al_total = AlignedSums.zero()
    for ss in sums:
        per[ss.label] = ss.raw
        g = ss.group
        groups[g] = groups[g] + ss.raw if g in groups else ss.raw
        if with_aligned:
            al = ss.aligned
            if al is None:
                raise ValueError(f"scenario {ss.label!r}: aligned sums were not computed")
            al_per[ss.label] = al
            al_groups[g] = al_groups[g] + al if g in al_groups else al
            al_total = al_total + al
    total = sum(per.values(), start=ErrorSums(np.zeros(len(QUANTITIES)), np.zeros(len(QUANTITIES)), 0))
    breakdown = total.as_dict()
    if with_aligned:
        breakdown.update(al_total.as_dict())
    if objective.aligned:
        per, groups, total = al_per, al_groups, al_total  # type: ignore[assignment]
    q, s = objective.quantity, objective.statistic
    group_scores = {g: v.value(q, s) for g, v in groups.items()}
    score = total.value(q, s) if aggregate == "pooled" else _aggregate(group_scores.values(), aggregate)
    scenarios = {k: v.value(q, s) for k, v in per.items()}
    if objective.spread:  # the stability term (an objective without one keeps its bits)
        score = float(score + objective.spread * np.std(list(scenarios.values())))
    return FitnessResult(score=score, breakdown=breakdown, groups=group_scores, scenarios=scenarios)


def score_estimates(scenarios: Sequence[Scenario], estimates: Sequence[np.ndarray],
                    objective: Objective = Objective(), aggregate: str = "mean",
                    aligned: bool = False, window: float = WINDOW_S) -> FitnessResult:
    """Score given estimates (one (N, 7) array per scenario).

    The heading-aligned metrics (:mod:`evo.fitness.aligned`: per stream, per window of
    ``window`` seconds, per frame) are computed when the objective is one of them or
    ``aligned`` is set; they then follow the raw ones in the breakdown.
    """
    check_value(aggregate, AGGREGATE, "aggregate")
    with_aligned = aligned or objective.aligned
    return result_from_sums([scenario_sums(sc, est, with_aligned, window) for sc, est in zip(scenarios, estimates)],
                            objective, aggregate, aligned)


def score(target: Any, scenarios: Sequence[Scenario], objective: Objective = Objective(),
          aggregate: str = "mean", aligned: bool = False) -> FitnessResult:
    """Run ``target`` (a config of any estimator family, or a baseline's name) on every
    scenario and score it: a pure function."""
    return score_estimates(scenarios, [estimate(target, sc) for sc in scenarios], objective, aggregate, aligned)


class Fitness:
    """A fitness function over fixed scenarios.

    Args:
        specs: the scenarios (simulated on first use, once): anything with a
            ``simulate() -> Scenario`` method, a label and a group.
        objective: an :class:`Objective` or its name ("positions_mae").
        aggregate: how group scores combine: "mean", "worst" or "pooled".
        aligned: also put the heading-aligned metrics in every breakdown (for reports).
    """

    def __init__(self, specs: Sequence[ScenarioSpec], objective: Objective | str = Objective(),
                 aggregate: str = "mean", aligned: bool = False) -> None:
        if not specs:
            raise ConfigError("a fitness needs at least one scenario")
        check_value(aggregate, AGGREGATE, "aggregate")
        self.specs = tuple(specs)
        self.objective = Objective.parse(objective) if isinstance(objective, str) else objective
        self.aggregate = aggregate
        self.aligned = aligned
        self._scenarios: list[Scenario] | None = None

    @property
    def scenarios(self) -> list[Scenario]:
        if self._scenarios is None:
            self._scenarios = [s.simulate() for s in self.specs]
        return self._scenarios

    @property
    def frames(self) -> int:
        return sum(len(s) for s in self.scenarios)

    def evaluate(self, target: Any) -> FitnessResult:
        """The score of a config of any family, or of a baseline by name."""
        return score(target, self.scenarios, self.objective, self.aggregate, self.aligned)

    def baseline(self, name: str) -> FitnessResult:
        """The score of a baseline ("zeros" or "gravity")."""
        return self.evaluate(name)

    def __call__(self, config: Any) -> float:
        return self.evaluate(config).score
