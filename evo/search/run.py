"""Long searches on disk: making a run folder, and running or resuming its search (thesis:
"Finding optimal algorithm settings"; SPEC §6; docs/search.md "Run folders", "Resume").

:func:`create_run` validates everything (the strategy is built once) before it makes the
folder, and removes what it made if writing fails. :func:`run_search` takes the run's lock,
checks a checkpoint completely (its integrity, its settings digest, the CSVs' content up to
it) before it changes any file, records new execution settings, and runs
:class:`~evo.search.loop.RunLoop` with the run-folder callbacks.
"""

from __future__ import annotations

import contextlib
import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from evo.atomic import atomic_write_text
from evo.errors import EvoError
from evo.fitness.fitness import FitnessResult
from evo.search.callbacks import (
    BREAKDOWN, Checkpoint, CsvLog, HallOfFameFiles, OnGeneration, ProgressBar, check_checkpoint,
    check_checkpoint_history, check_checkpoint_values, evaluation_rows, history_rows,
)
from evo.search.folder import FILES, HISTORY_COLUMNS, RESCORE_COLUMNS, RunFolder, csv_line, evaluation_columns
from evo.search.loop import Callback, RunLoop
from evo.search.operators.termination import any_of
from evo.search.parallel import Evaluator
from evo.search.refresh import Draws
from evo.search.settings import RunSettings, check_schedule, make_strategy, training_specs
from evo.search.validation import Validation, check_disjoint, validation_specs


@dataclass
class RunOutcome:
    folder: Path
    generations: int
    evaluations: int
    best: float
    reason: str | None


def _groups(settings: RunSettings) -> list[str]:
    return list(dict.fromkeys(s.group for s in training_specs(settings)))


def create_run(settings: RunSettings, runs_dir: Path | str) -> Path:
    """Make ``runs_dir/NAME`` with its settings and CSV headers; refuses an existing name."""
    make_strategy(settings)  # every parameter checked before anything is made
    check_schedule(settings)  # a validation schedule the run would never reach: refused
    check_disjoint(settings)  # a validation set sharing a seed with train or held-out: refused
    groups = _groups(settings)
    runs = Path(runs_dir)
    if runs.exists() and not runs.is_dir():
        raise EvoError(f"{runs}: --runs-dir is not a folder")
    folder = runs / settings.name
    try:
        runs.mkdir(parents=True, exist_ok=True)
        folder.mkdir()
    except FileExistsError:
        raise EvoError(f"{folder} already exists; resume it with --resume {folder}, or pick another --name") from None
    except OSError as exc:
        raise EvoError(f"{folder}: cannot make the run folder ({exc.strerror})") from None
    rf = RunFolder(folder)
    try:
        rf.write_settings(settings)
        atomic_write_text(rf.file("evaluations.csv"),
                          csv_line(evaluation_columns(settings.space.genes.names, BREAKDOWN, groups,
                                                      settings.race.on)))
        atomic_write_text(rf.file("history.csv"), csv_line(HISTORY_COLUMNS))
        if settings.refresh:
            atomic_write_text(rf.file("rescores.csv"), csv_line(RESCORE_COLUMNS))
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)  # only what this call made
        raise
    return folder


def discard_unstarted(folder: Path | str) -> bool:
    """Remove a run folder :func:`create_run` made whose search failed before its first
    checkpoint (a refused scenario set, a backend that would not start): such a folder holds
    nothing to resume and would block both ``--name`` and ``--resume``. A folder with a
    checkpoint, or with any file a new run does not hold, is left alone. True if removed."""
    rf = RunFolder(folder)
    made = set(FILES) - {"checkpoint.json"}  # without a checkpoint nothing in them can be resumed
    try:
        names = {p.name for p in rf.path.iterdir()}
    except OSError:
        return False
    if not names <= made:
        return False
    shutil.rmtree(rf.path, ignore_errors=True)
    return True


def run_search(folder: Path | str, settings: RunSettings, progress: bool = True,
               on_generation: Callable[[int], None] | None = None) -> RunOutcome:
    """Run (or continue) the search of a run folder until a termination criterion holds.

    Args:
        folder: a folder made by :func:`create_run` (possibly with a checkpoint).
        settings: its settings (possibly with changed execution settings, recorded here once
            the checkpoint has been checked).
        progress: show a tqdm bar on stderr (only if stderr is a terminal).
        on_generation: called with the generation number after each checkpoint.
    """
    rf = RunFolder(folder)
    with rf.lock():
        loop, evaluator = build_loop(rf, settings, progress, on_generation)
        if rf.exists("checkpoint.json") or rf.exists("checkpoint.pkl"):
            load_checkpoint(rf, settings, loop)
        # A finished run resumed without new stopping criteria starts no workers.
        done = loop.termination.done(loop.tstate()) is not None
        with contextlib.nullcontext(evaluator) if done else evaluator:
            # recorded only now that the workers (or the scheduler) have really started: a
            # resume refused by its backend changes nothing
            if rf.settings() != settings:
                rf.write_settings(settings)  # new stopping/execution settings only
            reason = loop.run()
    strategy = loop.strategy
    return RunOutcome(rf.path, strategy.generation, strategy.evaluations,
                      strategy.best.score if strategy.best else math.inf, reason)


def load_checkpoint(rf: RunFolder, settings: RunSettings, loop: RunLoop) -> dict:
    """Read the run's checkpoint into ``loop`` after every check a resume makes, changing
    nothing: its settings digest, its values (types and ranges, even under a matching
    checksum), the CSVs' recorded prefixes, and its generation and best against history.csv.
    Returns the checkpoint's payload."""
    source = str(rf.file("checkpoint.json"))
    checkpoint = rf.read_checkpoint()
    check_checkpoint(checkpoint, settings, str(rf.path))
    check_checkpoint_values(checkpoint, settings, rf, source)
    loop.load(checkpoint, source)  # checks the CSVs; changes nothing
    check_checkpoint_history(rf, checkpoint, source)
    return checkpoint


def build_loop(rf: RunFolder, settings: RunSettings, progress: bool = False,
               on_generation: Callable[[int], None] | None = None) -> tuple[RunLoop, Evaluator]:
    """The run loop of a run folder with its callbacks, and its (not yet entered) evaluator."""
    strategy = make_strategy(settings)
    codec = settings.space
    evaluator = Evaluator(training_specs(settings), settings.objective, settings.aggregate, settings.n_jobs,
                          settings.backend, settings.scheduler or None)
    draws = Draws(evaluator.specs, settings.refresh)
    logs = [CsvLog(rf, "evaluations.csv", evaluation_rows(_groups(settings), settings.race.on)),
            CsvLog(rf, "history.csv", history_rows)]
    if settings.refresh:
        logs.append(CsvLog(rf, "rescores.csv", draws.rows))
    callbacks: list[Callback] = [*logs, HallOfFameFiles(rf, settings)]
    if settings.validation:
        check_disjoint(settings)
        val = validation_specs(settings)

        def validate(genomes: list) -> list[float]:
            return [r.score for r in evaluator.evaluate_on([codec.decode(g) for g in genomes], val)]
        callbacks.append(Validation(rf, settings, validate))  # before the checkpoint, which holds its state
    callbacks += [Checkpoint(rf, settings, [cb for cb in callbacks if cb.name]),
                  ProgressBar(settings.generations, settings.name, progress)]
    if on_generation:
        callbacks.append(OnGeneration(on_generation))

    racing = settings.race

    def score_on(genomes: list, specs: list) -> list[float]:
        return [r.score for r in evaluator.evaluate_on([codec.decode(g) for g in genomes], specs)]

    def evaluate(genomes: list) -> list[FitnessResult]:
        configs = [codec.decode(g) for g in genomes]
        specs = draws.before(strategy, score_on)  # a new draw: the hall (and elites) scored on it first
        if not racing.on:
            return evaluator.evaluate_on(configs, specs)
        return evaluator.race(configs, specs, racing, strategy.hall.bar)

    termination = any_of(settings.generations, settings.time_budget or None, settings.stagnation or None)
    return RunLoop(strategy, evaluate, termination, callbacks, track_hall=bool(settings.refresh)), evaluator
