"""A run's settings: what its results depend on and how it executes (thesis: "Finding
optimal algorithm settings"; SPEC §6; docs/search.md "Run folders").

:class:`RunSettings` is validated declaratively (:data:`RUN_CONSTRAINTS`, in the vocabulary
of :mod:`evo.schema`); the strategy's own parameters (population, elite, tournament, ...)
are a per-strategy table, checked against that strategy's declaration. The estimator family
(``estimator``) names whose search space ``space`` is. As ``settings.toml``::

    run_format = 2
    [run]            # name, estimator, regime, scenario_set, ..., strategy, seed, ...
    [strategy.ga]    # population = 32, elite = 2, tournament = 3, ...
    [space]          # the family's search space
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from evo import __version__
from evo.errors import ConfigError, EvoError, ScenarioError
from evo.estimator.family import Codec
from evo.estimator.registry import DEFAULT_FAMILY, default_space, get_family, space_from_dict
from evo.fitness.fitness import AGGREGATE, Objective
from evo.fitness.scenario import ScenarioSpec, check_frames
from evo.fitness.scenarios import REFRESHABLE, check_set, scenario_set, split_set
from evo.schema import Interval, IsBool, Matches, OneOf, check_fields, show
from evo.search.base import Strategy, plain, resolve_params
from evo.search.parallel import BACKENDS, check_scheduler
from evo.search.racing import RACING_CONSTRAINTS, Racing, check_bound
from evo.search.registry import DEFAULT_STRATEGY, get_strategy

#: Version of the run-folder layout; a resume refuses any other (``evo convert-run`` converts 1).
RUN_FORMAT = 2
#: The regimes a run may name; "all" trains on the union of the three speed regimes.
RUN_REGIMES: tuple[str, ...] = ("fast", "medium", "slow", "all")
ALL_REGIMES: tuple[str, ...] = ("fast", "medium", "slow")
TRAINABLE_SETS: tuple[str, ...] = ("train", "train-noisy", "sweep", "mocap", "train-live", "logs")
#: Sets that ignore the regime (one set for a whole run).
REGIMELESS_SETS: tuple[str, ...] = ("sweep", "mocap", "logs")
#: Validation scenarios per regime a run gets when it does not say (issue 28 item 2: the
#: validation pick of the default setup was better on held-out in 6 of 10 seeds and worse in 1,
#: p = 0.031; docs/search.md "Validation"); 0 for a run too short for the schedule or trained
#: on a fixed set (clips, sweeps, sessions).
DEFAULT_VALIDATION = 3
#: Settings that change only how (and how long) a run executes; a resume may change them.
EXECUTION: tuple[str, ...] = ("n_jobs", "backend", "scheduler", "generations", "time_budget", "stagnation",
                               "validation_patience")

#: The defaults a settings digest leaves out, frozen: a digest must not change when a
#: default does, or old checkpoints would be disowned. These are the defaults of run
#: format 2 before racing (``racing`` and ``racing_keep`` at the values that keep old results).
DIGEST_BASELINE: dict[str, Any] = {
    "estimator": DEFAULT_FAMILY, "regime": "all", "scenario_set": "train", "scenarios_count": 3,
    "scenario_duration": 60.0, "dt": 0.03, "objective": "positions_mae", "aggregate": "mean",
    "strategy": "ga", "seed": 1, "seed_handset": True, "hall_of_fame": 10, "racing": "off",
    "racing_keep": 0.5, "logs_dir": "", "validation": 0, "validation_every": 5, "refresh": 0,
}
#: Run settings added to run format 2 later, with the value a settings file without them means.
ADDED_LATER: dict[str, Any] = {k: DIGEST_BASELINE[k] for k in ("racing", "racing_keep", "validation",
                                                                "validation_every", "refresh")}

RUN_CONSTRAINTS = {
    "name": Matches(r"[A-Za-z0-9][A-Za-z0-9_.-]*", "must use letters, digits, '_', '-' and '.', no '/'"),
    "scenarios_count": Interval(1, 100_000, integer=True),
    "scenario_duration": Interval(0.0, 86_400.0, lo_open=True),
    "dt": Interval(1e-4, 1.0),
    "aggregate": AGGREGATE,
    "seed": Interval(0, 2**63 - 1, integer=True),
    "seed_handset": IsBool,
    "hall_of_fame": Interval(1, 10_000, integer=True),
    **RACING_CONSTRAINTS,
    "validation": Interval(0, 100_000, integer=True),
    "validation_every": Interval(1, 10**9, integer=True),
    "validation_patience": Interval(0, 10**9, integer=True),
    "refresh": Interval(0, 10**9, integer=True),
    "generations": Interval(1, 10**9, integer=True),
    "time_budget": Interval(0.0, 1e12),
    "stagnation": Interval(0, 10**9, integer=True),
    "n_jobs": Interval(1, 4096, integer=True),
    "backend": OneOf(BACKENDS),
    "scheduler": Matches(r"[^\s]*", "must be an address such as tcp://host:8786", bad=("two words", 3)),
}


@dataclass(frozen=True)
class RunSettings:
    """Everything a run's results depend on (and how it is executed).

    ``racing`` and ``racing_keep`` name a racing rule (:mod:`evo.search.racing`; successive
    halving by default, over 6 training scenarios of 30 s per regime: 3.6 times faster than
    racing off over 3 of 60 s, for an all-regime run, with a held-out score no worse;
    docs/search.md "Racing"). ``n_jobs``, ``backend`` and ``scheduler`` change only the speed, never a result; a
    resume may change them and the stopping criteria (:data:`EXECUTION`). ``validation``
    (scenarios per regime, 0: off) and ``validation_every`` (generations) re-score the hall of
    fame on a validation set that picks what ``evo export`` takes (:mod:`evo.search.validation`;
    it changes nothing in the search). Not given (None), it is :data:`DEFAULT_VALIDATION` for a
    run on a generated training set at least ``validation_every`` generations long, else 0
    (issue 28: the validation pick measured better on held-out; docs/search.md "Validation");
    the resolved value is what settings.toml records. ``validation_patience`` (a stopping
    criterion, 0: never) ends the run once that many validation points in a row found no
    better validation score. ``refresh`` (generations, 0: off) draws the training scenarios
    afresh every that many generations (:mod:`evo.search.refresh`). ``strategy_params``
    holds the strategy's own parameters as given (name, value) pairs; ``space`` is None for
    the family's default space.
    """

    name: str
    estimator: str = DEFAULT_FAMILY
    regime: str = "all"
    scenario_set: str = "train"
    scenarios_count: int = 6
    scenario_duration: float = 30.0
    dt: float = 0.03
    objective: str = "positions_mae"
    aggregate: str = "mean"
    strategy: str = DEFAULT_STRATEGY
    strategy_params: tuple[tuple[str, Any], ...] = ()
    seed: int = 1
    seed_handset: bool = True
    hall_of_fame: int = 10
    racing: str = "halving"
    racing_keep: float = 0.5
    validation: int | None = None
    validation_every: int = 5
    validation_patience: int = 0
    refresh: int = 0
    generations: int = 60
    time_budget: float = 0.0
    stagnation: int = 15
    n_jobs: int = 2
    backend: str = "loky"
    scheduler: str = ""
    space: Any = None
    logs_dir: str = ""

    def __post_init__(self) -> None:
        if self.validation is None:  # the default: on where its schedule and its set fit the run
            fits = (isinstance(self.generations, int) and isinstance(self.validation_every, int)
                    and self.generations >= self.validation_every and isinstance(self.scenario_set, str)
                    and split_set(self.scenario_set)[0] in REFRESHABLE)
            object.__setattr__(self, "validation", DEFAULT_VALIDATION if fits else 0)
        if RUN_CONSTRAINTS["name"].error(self.name):
            raise ConfigError(f"run name {self.name!r}: use letters, digits, '_', '-' and '.', no '/'")
        if self.regime not in RUN_REGIMES:
            raise ScenarioError(f"unknown regime {self.regime!r}; known: {', '.join(RUN_REGIMES)}")
        check_set(self.scenario_set)
        if split_set(self.scenario_set)[0] not in TRAINABLE_SETS:
            raise ScenarioError(f"scenario set {self.scenario_set!r} is for judging, not training; "
                                f"train on {' or '.join(TRAINABLE_SETS)}")
        Objective.parse(self.objective)
        if (self.scenario_set == "logs") != bool(self.logs_dir):
            raise ScenarioError("--logs-dir goes with --scenarios logs, and --scenarios logs needs --logs-dir DIR")
        check_fields({f.name: getattr(self, f.name) for f in fields(self)}, RUN_CONSTRAINTS)
        check_bound(self.race, Objective.parse(self.objective))
        if split_set(self.scenario_set)[0] not in ("mocap", "logs"):  # their clips and sessions set the length
            check_frames(self.scenario_duration, self.dt, "scenario_duration", ConfigError)
        if self.refresh and split_set(self.scenario_set)[0] not in REFRESHABLE:
            raise ConfigError(f"--refresh {self.refresh}: the {self.scenario_set!r} set is fixed (clips, sweeps or "
                              f"sessions); only {' and '.join(REFRESHABLE)} are drawn afresh")
        check_scheduler(self.backend, self.scheduler)  # here too, so a settings file's is named
        if self.validation_patience and not self.validation:
            raise ConfigError("--validation-patience goes with --validation N (the number of validation scenarios "
                              "per regime)")
        if not get_family(self.estimator).searchable:
            raise ConfigError(f"estimator family {self.estimator!r} has no search space to evolve")
        if self.space is None:
            object.__setattr__(self, "space", default_space(self.estimator, gyro=split_set(self.scenario_set)[1]))
        resolve_params(get_strategy(self.strategy), dict(self.strategy_params))

    @property
    def regimes(self) -> tuple[str, ...]:
        return ALL_REGIMES if self.regime == "all" else (self.regime,)

    @property
    def race(self) -> Racing:
        """The racing rule (:mod:`evo.search.racing`)."""
        return Racing(self.racing, self.racing_keep)

    @property
    def params(self) -> dict[str, Any]:
        """The strategy's parameters as given."""
        return dict(self.strategy_params)

    def resolved_params(self) -> dict[str, Any]:
        """Every declared parameter of the strategy, defaults filled in (derived ones left out)."""
        full = resolve_params(get_strategy(self.strategy), self.params)
        return {k: v for k, v in full.items() if v is not None}

    def to_dict(self) -> dict[str, Any]:
        run = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("space", "strategy_params")}
        return {"run_format": RUN_FORMAT, "evo_version": __version__, "regimes": list(self.regimes),
                "run": run, "strategy": {self.strategy: self.resolved_params()}, "space": self.space.to_dict()}

    def digest(self) -> str:
        """SHA-256 of everything the results depend on (not the execution settings). Settings
        equal to :data:`DIGEST_BASELINE` are left out, so neither a setting added to a later
        evo (with the value that keeps old results) nor a changed default disowns old
        checkpoints."""
        run = {k: v for k, v in self.to_dict()["run"].items()
               if k not in EXECUTION and (k not in DIGEST_BASELINE or v != DIGEST_BASELINE[k])}
        declared = {p.name: p.default for p in get_strategy(self.strategy).parameters}
        params = {k: v for k, v in self.resolved_params().items() if v != declared.get(k)}
        data = {"run": run, "strategy": {self.strategy: params}, "space": self.space.to_dict()}
        return hashlib.sha256(json.dumps(plain(data), sort_keys=True).encode()).hexdigest()

    @staticmethod
    def from_dict(data: Any, source: str) -> "RunSettings":
        if not isinstance(data, dict) or "run_format" not in data:
            raise EvoError(f"{source}: not a run's settings file (no run_format)")
        if data["run_format"] != RUN_FORMAT:
            hint = (f"; if you trust its origin, convert it with 'evo convert-run {source.rsplit('/', 1)[0]} --trust'"
                    if data["run_format"] == 1 else "; resume it with the evo that wrote it")
            raise EvoError(f"{source}: run format {data['run_format']!r}, but this evo ({__version__}) "
                           f"reads run format {RUN_FORMAT} only{hint}")
        unknown = set(data) - {"run_format", "evo_version", "regimes", "run", "strategy", "space"}
        if unknown:
            raise ConfigError(f"{source}: unknown key {sorted(unknown)[0]!r}")
        run = data.get("run")
        if not isinstance(run, dict):
            raise ConfigError(f"{source}: missing table [run]")
        known = {f.name for f in fields(RunSettings)} - {"space", "strategy_params"}
        for key in run:
            if key not in known:
                raise ConfigError(f"{source}: [run] unknown key {key!r}")
        run = {**ADDED_LATER, **run}  # a file from before a setting existed ran without it
        texts = {f.name for f in fields(RunSettings) if f.type == "str"}
        for key in sorted(texts & set(run)):  # text before anything parses it (objective, set, ...)
            if not isinstance(run[key], str):
                raise ConfigError(f"{source}: [run] {key} must be text, got {show(run[key])}")
        strategy = run.get("strategy", DIGEST_BASELINE["strategy"])
        tables = data.get("strategy", {})
        if not isinstance(tables, dict) or set(tables) - {strategy} or not isinstance(tables.get(strategy, {}), dict):
            raise ConfigError(f"{source}: [strategy] holds one table, [strategy.{strategy}]")
        family = run.get("estimator", DEFAULT_FAMILY)
        if not isinstance(family, str):
            raise ConfigError(f"{source}: [run] estimator must be a family name, got {family!r}")
        space = space_from_dict(data.get("space", {}), f"{source} [space]", family)
        try:
            return RunSettings(**run, strategy_params=tuple(tables.get(strategy, {}).items()), space=space)
        except TypeError as exc:
            raise ConfigError(f"{source}: [run] {exc}") from None
        except EvoError as exc:
            raise type(exc)(f"{source}: {exc}") from None


def check_schedule(settings: RunSettings) -> None:
    """A new run with validation must reach its first validation point (one error, with the
    minimum). Only a new run: a resume may stop a run earlier (``--generations`` is an
    execution setting), and validation then scores the hall at the last generation."""
    if settings.validation and settings.generations < settings.validation_every:
        raise ConfigError(f"--generations {settings.generations} is too small for the validation schedule "
                          f"(--validation-every {settings.validation_every}): give at least "
                          f"{settings.validation_every} generations, or a smaller --validation-every")


def training_specs(settings: RunSettings) -> list[ScenarioSpec]:
    """The scenarios a run trains on: the named set of each of its regimes."""
    specs: list[ScenarioSpec] = []
    for regime in settings.regimes:
        specs += scenario_set(settings.scenario_set, regime, count=settings.scenarios_count,
                              duration=settings.scenario_duration, dt=settings.dt, folder=settings.logs_dir or None)
        if split_set(settings.scenario_set)[0] in REGIMELESS_SETS:
            break  # these sets ignore the regime
    return specs


def make_strategy(settings: RunSettings) -> Strategy:
    """The run's strategy over its family's genes, seeded with the space's starting genomes."""
    codec: Codec = settings.space
    seeds = codec.seeds() if settings.seed_handset else []
    cls = get_strategy(settings.strategy)
    return cls(codec.genes, seed=settings.seed, hall_of_fame=settings.hall_of_fame, seeds=seeds,
               key=codec.key, **settings.params)


def generation_stats(scores: Any) -> tuple[float, float, float, float]:
    """best, mean, median, worst of one generation's scores (lower is better)."""
    import statistics

    s = [float(v) for v in scores]
    return min(s), float(np.mean(s)), float(statistics.median(s)), max(s)


__all__ = ["DEFAULT_VALIDATION", "DIGEST_BASELINE", "ADDED_LATER", "RUN_FORMAT", "RUN_REGIMES", "ALL_REGIMES", "TRAINABLE_SETS", "EXECUTION", "RUN_CONSTRAINTS",
           "RunSettings", "check_schedule", "training_specs", "make_strategy", "generation_stats"]
