"""evo from Python: configs, simulation, evaluation and evolution in a few calls (issue 25
item 4; docs/api.md, whose examples run as doctests).

The same paths the command line takes, as plain data in and out: configs are the frozen
dataclasses the TOML files hold, scenarios are :class:`~evo.fitness.scenario.ScenarioSpec`
values, tables are pandas DataFrames in the long form of ``evo evaluate -o`` (one row per
set, regime, estimator and quantity, with ``mae`` and ``mse``). An evolution is a run folder,
as ``evo evolve`` makes it: resumable, exportable, and the same bits for a seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np
import pandas as pd

from evo.estimator.baselines import BASELINES
from evo.estimator.registry import estimate as _estimate
from evo.estimator.registry import load_config as _load_config
from evo.estimator.registry import save_config as _save_config
from evo.fitness.scenario import ScenarioSpec

__all__ = ["load_config", "save_config", "simulate", "estimate", "evaluate", "evolve", "EvolutionResult"]


def load_config(name_or_path: str | Path) -> Any:
    """A config from a TOML file, or a preset's name (``evo presets`` lists them).

    Args:
        name_or_path: a file, or a preset such as ``"real-motion"``.

    Returns:
        The config (a frozen dataclass of its family).
    """
    return _load_config(name_or_path)


def save_config(config: Any, path: str | Path, header: str = "") -> None:
    """Write ``config`` as TOML (atomically), with ``header`` as leading comment lines."""
    _save_config(config, path, header)


def simulate(regime: str = "slow", duration: float = 30.0, seed: int = 0, **spec: Any) -> Any:
    """A simulated scenario: frames (times, readings) and the true angles, from a seed.

    Args:
        regime: ``"fast"``, ``"medium"``, ``"slow"`` or ``"all"``.
        duration: seconds of motion.
        seed: the scenario's seed (the same seed gives the same bits).
        **spec: any other field of :class:`~evo.fitness.scenario.ScenarioSpec` (``noise``,
            ``gyro``, ``calibration``, ``dt``, ...).

    Returns:
        A scenario with ``frames`` (``t``, ``observed``, ``angles``) and ``geometry``.
    """
    return ScenarioSpec(seed=seed, regime=regime, duration=duration, **spec).simulate()


def estimate(config: Any, scenario: Any) -> np.ndarray:
    """The estimator's angles (N, 7), in rad, over a scenario's frames (a config, a preset's
    name, or a baseline name such as ``"gravity"``)."""
    return _estimate(_target(config), scenario)


def _target(c: Any) -> Any:
    """A config, or a baseline's name as is; a preset's name or a file loaded."""
    return load_config(c) if isinstance(c, (str, Path)) and str(c) not in BASELINES else c


def _targets(configs: Mapping[str, Any] | Iterable[Any]) -> dict[str, Any]:
    if isinstance(configs, Mapping):
        items = list(configs.items())
    else:
        items = [(str(c) if isinstance(c, (str, Path)) else f"config{i + 1}", c) for i, c in enumerate(configs)]
    return {Path(name).stem if name.endswith(".toml") else name: _target(c) for name, c in items}


def evaluate(configs: Mapping[str, Any] | Iterable[Any], scenarios: str = "heldout",
             regimes: Iterable[str] = ("fast", "medium", "slow"), count: int = 3, duration: float = 60.0,
             objective: str = "positions_mae") -> pd.DataFrame:
    """Score configs (and baselines by name) on a named scenario set, as ``evo evaluate`` does.

    Args:
        configs: ``{name: config}``, or a list of configs, preset names, files or baseline names.
        scenarios: a set name (``"train"``, ``"heldout"``, ``"mocap"``, any ``SET+gyro``, ...).
        regimes: the regimes to simulate (ignored by ``mocap``, which uses every clip).
        count: scenarios per regime and variant.
        duration: seconds per scenario.
        objective: the objective named in the score (``QUANTITY_STATISTIC``).

    Returns:
        The long table: columns ``set, regime, estimator, quantity, mae, mse, unit``.
    """
    from evo.report.evaluation import evaluate_all, evaluate_mocap
    from evo.fitness.fitness import Objective
    from evo.fitness.scenarios import check_set, split_set

    targets = _targets(configs)
    check_set(scenarios)
    obj = Objective.parse(objective)
    if split_set(scenarios)[0] in ("mocap", "logs"):
        table = evaluate_mocap(targets, None, obj, scenarios)[0]
    else:
        table = evaluate_all(targets, scenarios, list(regimes), count, duration, obj)[0]
    return table.reset_index(drop=True)


@dataclass(frozen=True)
class EvolutionResult:
    """What an evolution leaves: its folder and, read from it, the best and the record.

    Attributes:
        folder: the run folder (``evo evolve --resume`` and ``evo export`` take it).
        best_config: the best config found (the hall of fame's rank 1).
        best_score: its objective value on the training scenarios.
        generations: generations run.
        reason: why it stopped.
        history: one row per generation (``history.csv``).
        evaluations: one row per evaluated candidate (``evaluations.csv``).
    """

    folder: Path
    best_config: Any
    best_score: float
    generations: int
    reason: str | None
    history: pd.DataFrame = field(repr=False)
    evaluations: pd.DataFrame = field(repr=False)

    def export(self, path: str | Path, rank: int | None = None) -> Any:
        """Write the hall of fame's ``rank`` as a config file with its provenance (``evo
        export``; None: rank 1, or for a run with ``validation`` the entry best on it)."""
        from evo.cli import main

        given = [] if rank is None else ["--rank", str(rank)]
        code = main(["export", str(self.folder), *given, "-o", str(path)])
        if code:
            raise RuntimeError(f"evo export {self.folder} -o {path} failed (exit {code}); see the message above")
        return load_config(path)


def evolve(name: str, runs_dir: str | Path = "runs", callback: Callable[[int], None] | None = None,
           progress: bool = False, **settings: Any) -> EvolutionResult:
    """Run a new evolution in ``runs_dir/name`` (the settings of ``evo evolve``).

    Args:
        name: the run folder's name (refused if it exists: resume it with ``evo evolve --resume``).
        runs_dir: where the folder goes.
        callback: called with the generation number after each generation's checkpoint.
        progress: show the progress bar.
        **settings: fields of :class:`~evo.search.settings.RunSettings`: ``estimator``,
            ``regime``, ``generations``, ``seed``, ``scenarios_count``, ``scenario_duration``,
            ``n_jobs``, ``strategy``, ``space`` (a search space, or a space file's path, as
            ``evo evolve --space`` takes); ``population`` (and any other strategy parameter) as a
            keyword too.

    Returns:
        An :class:`EvolutionResult`.
    """
    from evo.search.run import create_run, run_search
    from evo.search.settings import RunSettings, get_strategy

    if isinstance(settings.get("space"), (str, Path)):  # a space file, as evo evolve --space takes
        from evo.estimator.registry import DEFAULT_FAMILY, load_space

        settings["space"] = load_space(str(settings["space"]), settings.get("estimator", DEFAULT_FAMILY))
    declared = {p.name for p in get_strategy(settings.get("strategy", RunSettings.strategy)).parameters}
    params = tuple((k, settings.pop(k)) for k in list(settings) if k in declared)
    rs = RunSettings(name=name, strategy_params=params, **settings)
    folder = create_run(rs, runs_dir)
    outcome = run_search(folder, rs, progress=progress, on_generation=callback)
    return _result(folder, outcome.generations, outcome.reason)


def _result(folder: Path, generations: int, reason: str | None) -> EvolutionResult:
    from evo.search.folder import RunFolder

    rf = RunFolder(folder)
    best = _load_config(rf.file("best.toml"))
    history = pd.read_csv(rf.file("history.csv"))
    evaluations = pd.read_csv(rf.file("evaluations.csv"))
    codec = rf.settings().space
    score = float(rf.hall_of_fame(codec.genes)[0]["score"])
    return EvolutionResult(folder=Path(folder), best_config=best, best_score=score, generations=generations,
                           reason=reason, history=history, evaluations=evaluations)
