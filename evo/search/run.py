"""Long searches on disk: the run folder, atomic checkpoints and resume (thesis: "Finding
optimal algorithm settings"; SPEC §6; docs/search.md "Run folders", "Resume").

A run lives in ``runs/NAME/``:

- ``settings.toml``: the resolved settings, the search space, the evo version and
  :data:`RUN_FORMAT`;
- ``history.csv``: one row per generation: generation, evaluations (so far), best, mean,
  median, worst (of that generation's evaluations), elapsed_s, best_so_far;
- ``evaluations.csv``: every evaluated genome: generation, index, the genes, score, the
  breakdown metrics (``<quantity>_<statistic>``) and the score per group (``group_<regime>``);
- ``hall_of_fame.csv`` (rank, score, generation, index, genes) and ``best.toml`` (the best
  config, loadable by :func:`evo.estimator.load_config`), rewritten atomically;
- ``checkpoint.pkl``: written atomically after each generation (temp file, fsync,
  ``os.replace``) with a magic header, the payload length and its SHA-256, so a truncated
  or damaged file is detected and refused rather than silently restarted.

CSV rows are appended each generation (memory stays flat over a long run); the checkpoint
records the byte length of each CSV, and a resume first cuts them back to those lengths, so
a run killed at any instant and resumed writes exactly the bytes of an uninterrupted run.
Numbers are written with Python's ``repr`` (shortest round-trip form), so they read back
bit for bit. The one column that cannot repeat is ``elapsed_s`` (wall time).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import hashlib
import io
import math
import os
import pickle
import re
import statistics
import sys
import time
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import tomli_w

from evo import __version__
from evo.errors import ConfigError, EvoError, ScenarioError
from evo.atomic import atomic_write_bytes, atomic_write_text
from evo.estimator.config import EstimatorConfig, save_config
from evo.fitness.fitness import AGGREGATES, FitnessResult, Objective
from evo.fitness.metrics import QUANTITIES, STATISTICS
from evo.fitness.scenario import ScenarioSpec
from evo.fitness.scenarios import SETS, scenario_set
from evo.handset import HANDSET
from evo.search.base import Strategy
from evo.search.ga import GeneticAlgorithm
from evo.search.operators.termination import TerminationState, any_of
from evo.search.parallel import BACKENDS, Evaluator
from evo.search.random_search import RandomSearch
from evo.search.space import DEFAULT_SPACE, SearchSpace

#: Version of the run-folder layout; a resume refuses any other.
RUN_FORMAT = 1
#: The regimes a run may name; "all" trains on the union of the three speed regimes.
RUN_REGIMES: tuple[str, ...] = ("fast", "medium", "slow", "all")
ALL_REGIMES: tuple[str, ...] = ("fast", "medium", "slow")
STRATEGIES: dict[str, type[Strategy]] = {"ga": GeneticAlgorithm, "random": RandomSearch}
TRAINABLE_SETS: tuple[str, ...] = ("train", "train-noisy", "sweep", "mocap", "train-live", "logs")
CHECKPOINT_MAGIC = b"EVOCKPT1"
HISTORY_COLUMNS: tuple[str, ...] = ("generation", "evaluations", "best", "mean", "median", "worst",
                                    "elapsed_s", "best_so_far")
BREAKDOWN: tuple[str, ...] = tuple(f"{q}_{s}" for q in QUANTITIES for s in STATISTICS)
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


# --- settings ---------------------------------------------------------------------------

@dataclass(frozen=True)
class RunSettings:
    """Everything a run's results depend on (and how it is executed).

    ``n_jobs``, ``backend`` and ``scheduler`` change only the speed, never a result; a
    resume may change them and the stopping criteria (generations, time budget, stagnation).
    """

    name: str
    regime: str = "all"
    scenario_set: str = "train"
    scenarios_count: int = 3
    scenario_duration: float = 60.0
    dt: float = 0.03
    objective: str = "positions_mae"
    aggregate: str = "mean"
    strategy: str = "ga"
    population: int = 32
    generations: int = 60
    elite: int = 2
    tournament: int = 3
    seed: int = 1
    seed_handset: bool = True
    hall_of_fame: int = 10
    time_budget: float = 0.0
    stagnation: int = 15
    n_jobs: int = 2
    backend: str = "loky"
    scheduler: str = ""
    space: SearchSpace = field(default=DEFAULT_SPACE)
    logs_dir: str = ""

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise ConfigError(f"run name {self.name!r}: use letters, digits, '_', '-' and '.', no '/'")
        if self.regime not in RUN_REGIMES:
            raise ScenarioError(f"unknown regime {self.regime!r}; known: {', '.join(RUN_REGIMES)}")
        if self.scenario_set not in SETS:
            raise ScenarioError(f"unknown scenario set {self.scenario_set!r}; known: {', '.join(SETS)}")
        if self.scenario_set not in TRAINABLE_SETS:
            raise ScenarioError(f"scenario set {self.scenario_set!r} is for judging, not training; "
                                f"train on {' or '.join(TRAINABLE_SETS)}")
        Objective.parse(self.objective)
        if self.aggregate not in AGGREGATES:
            raise ConfigError(f"aggregate must be one of {', '.join(AGGREGATES)}; got {self.aggregate!r}")
        if self.strategy not in STRATEGIES:
            raise ConfigError(f"unknown strategy {self.strategy!r}; known: {', '.join(STRATEGIES)}")
        if self.backend not in BACKENDS:
            raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}; got {self.backend!r}")
        for key, lo in (("scenarios_count", 1), ("population", 2), ("generations", 1), ("n_jobs", 1),
                        ("hall_of_fame", 1), ("tournament", 1), ("seed", 0), ("elite", 0), ("stagnation", 0)):
            v = getattr(self, key)
            if not isinstance(v, int) or isinstance(v, bool) or v < lo:
                raise ConfigError(f"{key} must be an integer >= {lo}, got {v!r}")
        for key in ("scenario_duration", "dt", "time_budget"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"{key} must be a finite number >= 0, got {v!r}")
        if self.scenario_duration <= 0:
            raise ConfigError(f"scenario_duration must be > 0, got {self.scenario_duration!r}")

    @property
    def regimes(self) -> tuple[str, ...]:
        return ALL_REGIMES if self.regime == "all" else (self.regime,)

    def to_dict(self) -> dict[str, Any]:
        run = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "space"}
        return {"run_format": RUN_FORMAT, "evo_version": __version__,
                "run": run, "regimes": list(self.regimes), "space": self.space.to_dict()}

    @staticmethod
    def from_dict(data: dict[str, Any], source: str) -> "RunSettings":
        if not isinstance(data, dict) or "run_format" not in data:
            raise EvoError(f"{source}: not a run's settings file (no run_format)")
        if data["run_format"] != RUN_FORMAT:
            raise EvoError(f"{source}: run format {data['run_format']!r}, but this evo ({__version__}) "
                           f"reads run format {RUN_FORMAT} only; resume it with the evo that wrote it")
        run = data.get("run")
        if not isinstance(run, dict):
            raise ConfigError(f"{source}: missing table [run]")
        known = {f.name for f in fields(RunSettings)} - {"space"}
        for key in run:
            if key not in known:
                raise ConfigError(f"{source}: [run] unknown key {key!r}")
        space = SearchSpace.from_dict(data.get("space", {}), f"{source} [space]")
        try:
            return RunSettings(**run, space=space)
        except TypeError as exc:
            raise ConfigError(f"{source}: [run] {exc}") from None


def training_specs(settings: RunSettings) -> list[ScenarioSpec]:
    """The scenarios a run trains on: the named set of each of its regimes."""
    specs: list[ScenarioSpec] = []
    for regime in settings.regimes:
        specs += scenario_set(settings.scenario_set, regime, count=settings.scenarios_count,
                              duration=settings.scenario_duration, dt=settings.dt, folder=settings.logs_dir or None)
        if settings.scenario_set in ("sweep", "mocap", "logs"):
            break  # these sets ignore the regime
    return specs


def seed_genomes(space: SearchSpace) -> list[np.ndarray]:
    """The hand-set configs as genomes, with the space's fixed climber settings put in
    (so a space that fixes, say, fewer halvings still starts from the thesis's weights);
    configs the space cannot represent are left out."""
    out = []
    for config, _ in HANDSET.values():
        c = config.climber
        climber = replace(c, **{k: getattr(space, k) for k in ("first_step", "halvings", "passes")
                                if not isinstance(getattr(space, k), tuple)})
        if space.stateless != "search":
            climber = replace(climber, stateless=space.stateless)
        try:
            out.append(space.encode(replace(config, climber=climber)))
        except ConfigError:
            continue
    return out


def make_strategy(settings: RunSettings) -> Strategy:
    seeds = seed_genomes(settings.space) if settings.seed_handset else []
    if settings.strategy == "ga":
        return GeneticAlgorithm(settings.space, population=settings.population, seed=settings.seed,
                                elite=settings.elite, tournament=settings.tournament, seeds=seeds,
                                hall_of_fame=settings.hall_of_fame)
    return RandomSearch(settings.space, population=settings.population, seed=settings.seed, seeds=seeds,
                        hall_of_fame=settings.hall_of_fame)


# --- files ------------------------------------------------------------------------------

def _fmt(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def _csv_line(values: Sequence[Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_fmt(v) for v in values])
    return buf.getvalue()


def evaluation_columns(settings: RunSettings, groups: Sequence[str]) -> list[str]:
    return ["generation", "index", *settings.space.names, "score", *BREAKDOWN, *(f"group_{g}" for g in groups)]


def hall_columns(space: SearchSpace) -> list[str]:
    return ["rank", "score", "generation", "index", *space.names]


def generation_stats(scores: Sequence[float]) -> tuple[float, float, float, float]:
    """best, mean, median, worst of one generation's scores (lower is better)."""
    s = [float(v) for v in scores]
    return min(s), float(np.mean(s)), float(statistics.median(s)), max(s)


def _write_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    body = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
    atomic_write_bytes(path, CHECKPOINT_MAGIC + len(body).to_bytes(8, "little") + hashlib.sha256(body).digest() + body)


def read_checkpoint(path: Path) -> dict[str, Any]:
    """A checkpoint's payload; :class:`EvoError` if it is missing, truncated or damaged."""
    try:
        blob = path.read_bytes()
    except FileNotFoundError:
        raise EvoError(f"{path}: no checkpoint (the run stopped before its first generation ended); "
                       f"delete {path.parent} and start the run again") from None
    head = len(CHECKPOINT_MAGIC) + 8 + 32
    if len(blob) < head or not blob.startswith(CHECKPOINT_MAGIC):
        raise EvoError(f"{path}: not an evo checkpoint, or truncated ({len(blob)} bytes); refusing to resume")
    n = int.from_bytes(blob[len(CHECKPOINT_MAGIC):len(CHECKPOINT_MAGIC) + 8], "little")
    digest, body = blob[len(CHECKPOINT_MAGIC) + 8:head], blob[head:]
    if len(body) != n:
        raise EvoError(f"{path}: checkpoint truncated ({len(body)} of {n} payload bytes); refusing to resume")
    if hashlib.sha256(body).digest() != digest:
        raise EvoError(f"{path}: checkpoint checksum mismatch (the file is damaged); refusing to resume")
    payload = pickle.loads(body)
    if payload.get("run_format") != RUN_FORMAT:
        raise EvoError(f"{path}: checkpoint of run format {payload.get('run_format')!r}, "
                       f"this evo reads {RUN_FORMAT}")
    return payload


def read_settings(folder: Path) -> RunSettings:
    """The settings of a run folder; one clear error if ``folder`` is not a run."""
    folder = Path(folder)
    path = folder / "settings.toml"
    if not folder.is_dir():
        raise EvoError(f"{folder}: no such run folder")
    if not path.is_file():
        raise EvoError(f"{folder}: not a run folder (no settings.toml)")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    return RunSettings.from_dict(data, str(path))


class _Lock:
    """An exclusive lock on a run folder (released by the kernel even on SIGKILL)."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / ".lock"

    def __enter__(self) -> "_Lock":
        self.fh = open(self.path, "a")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.fh.close()
            raise EvoError(f"{self.path.parent}: another evo process is running this run") from None
        return self

    def __exit__(self, *exc: Any) -> None:
        fcntl.flock(self.fh, fcntl.LOCK_UN)
        self.fh.close()


# --- the run ----------------------------------------------------------------------------

@dataclass
class RunOutcome:
    folder: Path
    generations: int
    evaluations: int
    best: float
    reason: str


def write_settings(folder: Path, settings: RunSettings) -> None:
    atomic_write_text(Path(folder) / "settings.toml",
                      f"# evo evolve run settings (run format {RUN_FORMAT}); written by evo {__version__}\n"
                      + tomli_w.dumps(settings.to_dict()))


def create_run(settings: RunSettings, runs_dir: Path | str) -> Path:
    """Make ``runs_dir/NAME`` with its settings and CSV headers; refuses an existing name."""
    folder = Path(runs_dir) / settings.name
    if folder.exists():
        raise EvoError(f"{folder} already exists; resume it with --resume {folder}, or pick another --name")
    folder.parent.mkdir(parents=True, exist_ok=True)
    folder.mkdir()
    groups = list(dict.fromkeys(s.group for s in training_specs(settings)))
    write_settings(folder, settings)
    atomic_write_text(folder / "evaluations.csv", _csv_line(evaluation_columns(settings, groups)))
    atomic_write_text(folder / "history.csv", _csv_line(HISTORY_COLUMNS))
    return folder


def _best_config(settings: RunSettings, strategy: Strategy, generation: int) -> EstimatorConfig:
    e = strategy.best
    config = settings.space.decode(e.genome)
    return replace(config, provenance=(
        ("run", settings.name), ("rank", "1"), ("generation", str(e.generation)), ("score", repr(e.score)),
        ("objective", settings.objective), ("aggregate", settings.aggregate),
        ("regimes", ",".join(settings.regimes)), ("scenario_set", settings.scenario_set),
        ("evo_version", __version__),
    ))


def _write_hall(folder: Path, settings: RunSettings, strategy: Strategy, generation: int) -> None:
    lines = [_csv_line(hall_columns(settings.space))]
    for rank, e in enumerate(strategy.hall.entries, start=1):
        lines.append(_csv_line([rank, e.score, e.generation, e.index, *e.genome]))
    atomic_write_text(folder / "hall_of_fame.csv", "".join(lines))
    if strategy.best is not None:
        save_config(_best_config(settings, strategy, generation), folder / "best.toml",
                    header=f"Best configuration of run '{settings.name}' (written by evo evolve).")


def _append(path: Path, text: str) -> int:
    with open(path, "a") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
        return fh.tell()


def run_search(folder: Path, settings: RunSettings, progress: bool = True,
               on_generation: Callable[[int], None] | None = None) -> RunOutcome:
    """Run (or continue) the search of a run folder until a termination criterion holds.

    Args:
        folder: a folder made by :func:`create_run` (possibly with a checkpoint).
        settings: its settings (possibly with changed execution settings).
        progress: show a tqdm bar on stderr (only if stderr is a terminal).
        on_generation: called with the generation number after each checkpoint.
    """
    folder = Path(folder)
    with _Lock(folder):
        return _run_locked(folder, settings, progress, on_generation)


def _run_locked(folder: Path, settings: RunSettings, progress: bool,
                on_generation: Callable[[int], None] | None) -> RunOutcome:
    from tqdm import tqdm

    strategy = make_strategy(settings)
    specs = training_specs(settings)
    groups = list(dict.fromkeys(s.group for s in specs))
    ckpt_path = folder / "checkpoint.pkl"
    eval_path, hist_path = folder / "evaluations.csv", folder / "history.csv"
    elapsed, best_so_far, best_gen, last_gen_s = 0.0, math.inf, -1, 0.0
    if ckpt_path.exists():
        state = read_checkpoint(ckpt_path)
        strategy.load_state_dict(state["strategy"])
        elapsed, best_so_far, best_gen = state["elapsed_s"], state["best_so_far"], state["best_generation"]
        last_gen_s = state["last_generation_s"]
        # Cut the CSVs back to what the checkpoint had seen: rows of a generation that was
        # cut short by a kill are written again, identically.
        for path, n in ((eval_path, state["evaluations_bytes"]), (hist_path, state["history_bytes"])):
            if path.stat().st_size < n:
                raise EvoError(f"{path}: shorter ({path.stat().st_size} bytes) than its checkpoint says ({n}); "
                               f"refusing to resume")
            os.truncate(path, n)
    termination = any_of(settings.generations, settings.time_budget or None, settings.stagnation or None)

    def tstate() -> TerminationState:
        return TerminationState(strategy.generation, elapsed, best_so_far, best_gen, last_gen_s)

    reason = termination.done(tstate())
    bar = tqdm(total=settings.generations, initial=strategy.generation, file=sys.stderr, unit="gen",
               desc=settings.name, disable=not (progress and sys.stderr.isatty()), dynamic_ncols=True)
    space = settings.space
    evaluator = Evaluator(specs, settings.objective, settings.aggregate, settings.n_jobs, settings.backend,
                          settings.scheduler or None)
    try:
        # A finished run resumed without new stopping criteria starts no workers.
        with evaluator if reason is None else contextlib.nullcontext(evaluator):
            while reason is None:
                t0 = time.monotonic()
                genomes = strategy.ask()
                results: list[FitnessResult] = evaluator.evaluate([space.decode(g) for g in genomes])
                scores = [r.score for r in results]
                strategy.tell(genomes, scores)
                gen = strategy.generation
                rows = [_csv_line([gen, i, *g, r.score, *(r.breakdown[k] for k in BREAKDOWN),
                                   *(r.groups.get(grp, math.nan) for grp in groups)])
                        for i, (g, r) in enumerate(zip(genomes, results))]
                eval_bytes = _append(eval_path, "".join(rows))
                b, mean, median, worst = generation_stats(scores)
                if b < best_so_far:
                    best_so_far, best_gen = b, gen - 1
                last_gen_s = time.monotonic() - t0
                elapsed += last_gen_s
                hist_bytes = _append(hist_path, _csv_line([gen, strategy.evaluations, b, mean, median, worst,
                                                           round(elapsed, 3), best_so_far]))
                _write_hall(folder, settings, strategy, gen)
                reason = termination.done(tstate())
                _write_checkpoint(ckpt_path, {
                    "run_format": RUN_FORMAT, "evo_version": __version__, "generation": gen,
                    "strategy": strategy.state_dict(), "elapsed_s": elapsed, "best_so_far": best_so_far,
                    "best_generation": best_gen, "last_generation_s": last_gen_s,
                    "evaluations_bytes": eval_bytes, "history_bytes": hist_bytes, "finished": reason,
                })
                bar.update(1)
                bar.set_postfix(best=f"{best_so_far:.4f}")
                if on_generation:
                    on_generation(gen)
    finally:
        bar.close()
    if strategy.best is not None:
        _write_hall(folder, settings, strategy, strategy.generation)
    return RunOutcome(folder, strategy.generation, strategy.evaluations,
                      strategy.best.score if strategy.best else math.inf, reason)


def search_in_memory(strategy: Strategy, evaluator: Evaluator, generations: int) -> list[tuple[float, ...]]:
    """A search without files (tests, benchmarks): the history rows (generation, evaluations,
    best, mean, median, worst, best_so_far) of ``generations`` generations."""
    history, best = [], math.inf
    space = strategy.space
    for _ in range(generations):
        genomes = strategy.ask()
        scores = [r.score for r in evaluator.evaluate([space.decode(g) for g in genomes])]
        strategy.tell(genomes, scores)
        stats = generation_stats(scores)
        best = min(best, stats[0])
        history.append((strategy.generation, strategy.evaluations, *stats, best))
    return history
