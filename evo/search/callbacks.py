"""The run loop's callbacks for a run folder (docs/search.md "Run folders", "Resume"): the
evaluations and history CSVs, the hall of fame and best config, the checkpoint, the progress
bar. Each writes through :class:`~evo.search.folder.RunFolder`.

CSV rows are appended each generation (memory stays flat over a long run). The checkpoint
binds itself to its run: it records each CSV's byte length and the SHA-256 of its content
up to there, and the digest of the settings the results depend on. A resume first checks all
of that (:meth:`CsvLog.load`, :func:`check_checkpoint`) and only then cuts the CSVs back to
those lengths, so a run killed at any instant and resumed writes exactly the bytes of an
uninterrupted run, and a checkpoint copied from another run is refused before any file
changes. The one column that cannot repeat is ``elapsed_s`` (wall time).
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from typing import Any, Callable, Sequence

from evo import __version__
from evo.atomic import atomic_write_text
from evo.errors import EvoError
from evo.estimator.registry import save_config
from evo.fitness.metrics import QUANTITIES, STATISTICS
from evo.search.faults import kill_point
from evo.search.folder import RunFolder, csv_line, hall_columns
from evo.schema import Interval, check_fields, check_value, is_number, show
from evo.search.loop import Callback, Generation, RunLoop

BREAKDOWN: tuple[str, ...] = tuple(f"{q}_{s}" for q in QUANTITIES for s in STATISTICS)


class CsvLog(Callback):
    """One appended CSV of the run folder; ``rows(loop, gen)`` gives a generation's lines."""

    def __init__(self, folder: RunFolder, filename: str, rows: Callable[[RunLoop, Generation], list[str]]) -> None:
        self.folder, self.filename, self.rows, self.name = folder, filename, rows, filename
        self.length: int | None = None
        self.hash: Any = None

    def load(self, loop: RunLoop, state: dict[str, Any]) -> None:
        where = f"{self.folder.file('checkpoint.json')}: callbacks.{self.filename}"
        if not isinstance(state, dict) or "bytes" not in state or "sha256" not in state:
            raise EvoError(f"{where} must hold bytes and sha256; refusing to resume")
        check_value(state["bytes"], COUNT, f"{where}.bytes", EvoError)  # inf, "", a list: one line
        if not isinstance(state["sha256"], str):
            raise EvoError(f"{where}.sha256 must be text, got {show(state['sha256'])}; refusing to resume")
        h = self.folder.prefix_digest(self.filename, int(state["bytes"]))
        if h.hexdigest() != state["sha256"]:
            raise EvoError(f"{self.folder.file(self.filename)}: its first {state['bytes']} bytes are not those its "
                           f"checkpoint recorded (a checkpoint of another run, or an edited file); refusing to resume")
        self.length, self.hash = int(state["bytes"]), h

    def on_start(self, loop: RunLoop) -> None:
        if self.length is None:  # a new run: the header the folder was made with
            self.length = self.folder.file(self.filename).stat().st_size
            self.hash = self.folder.prefix_digest(self.filename, self.length)
        else:  # rows of a generation cut short by a kill are written again, identically
            self.folder.truncate(self.filename, self.length)

    def on_generation(self, loop: RunLoop, gen: Generation) -> None:
        text = "".join(self.rows(loop, gen))
        self.length = self.folder.append(self.filename, text)
        self.hash.update(text.encode())
        kill_point(f"after-{self.filename}", gen.number)

    def state(self) -> dict[str, Any]:
        return {"bytes": self.length, "sha256": self.hash.hexdigest()}


def evaluation_rows(groups: Sequence[str], racing: bool = False) -> Callable[[RunLoop, Generation], list[str]]:
    def rows(loop: RunLoop, gen: Generation) -> list[str]:
        return [csv_line([gen.number, i, *g, r.score, *(r.breakdown[k] for k in BREAKDOWN),
                          *(r.groups.get(grp, math.nan) for grp in groups),
                          *((r.complete, r.rungs, r.partial, r.bound) if racing else ())])
                for i, (g, r) in enumerate(zip(gen.genomes, gen.results))]
    return rows


def history_rows(loop: RunLoop, gen: Generation) -> list[str]:
    b, mean, median, worst = gen.stats
    return [csv_line([gen.number, loop.strategy.evaluations, b, mean, median, worst, round(loop.elapsed, 3),
                      loop.best_so_far])]


class HallOfFameFiles(Callback):
    """``hall_of_fame.csv`` and ``best.toml`` after each generation and at the end."""

    def __init__(self, folder: RunFolder, settings: Any) -> None:
        self.folder, self.settings = folder, settings

    def write(self, loop: RunLoop) -> None:
        strategy, s = loop.strategy, self.settings
        lines = [csv_line(hall_columns(strategy.space.names))]
        for rank, e in enumerate(strategy.hall.entries, start=1):
            lines.append(csv_line([rank, e.score, e.generation, e.index, *e.genome]))
        atomic_write_text(self.folder.file("hall_of_fame.csv"), "".join(lines))
        e = strategy.best
        if e is None:
            return
        config = s.space.decode(e.genome)
        config = replace(config, provenance=(
            ("run", s.name), ("rank", "1"), ("generation", str(e.generation)), ("score", repr(e.score)),
            ("objective", s.objective), ("aggregate", s.aggregate), ("regimes", ",".join(s.regimes)),
            ("scenario_set", s.scenario_set), ("evo_version", __version__)))
        save_config(config, self.folder.file("best.toml"),
                    header=f"Best configuration of run '{s.name}' (written by evo evolve).")

    def on_generation(self, loop: RunLoop, gen: Generation) -> None:
        self.write(loop)
        kill_point("after-hall", gen.number)

    def on_end(self, loop: RunLoop) -> None:
        if loop.strategy.best is not None:
            self.write(loop)


class Checkpoint(Callback):
    """``checkpoint.json`` after each generation: loop counters, strategy, callbacks' state."""

    def __init__(self, folder: RunFolder, settings: Any, callbacks: Sequence[Callback]) -> None:
        self.folder, self.settings, self.callbacks = folder, settings, callbacks

    def on_generation(self, loop: RunLoop, gen: Generation) -> None:
        self.folder.write_checkpoint({
            "run_format": 2, "evo_version": __version__, "generation": gen.number,
            "settings_digest": self.settings.digest(), "strategy": loop.strategy.state_dict(),
            "loop": loop.state(), "callbacks": {cb.name: cb.state() for cb in self.callbacks if cb.name},
        })
        kill_point("after-checkpoint", gen.number)


def check_checkpoint(checkpoint: dict[str, Any], settings: Any, source: str) -> None:
    """Refuse a checkpoint made under other result settings (before anything changes)."""
    if checkpoint.get("settings_digest") != settings.digest():
        raise EvoError(f"{source}: the checkpoint was written under other settings than {source}'s "
                       f"settings.toml (another run's checkpoint, or hand-edited settings); refusing to resume")
    for key in ("strategy", "loop", "callbacks"):
        if not isinstance(checkpoint.get(key), dict):
            raise EvoError(f"{source}: checkpoint has no {key!r} table; refusing to resume")


COUNT = Interval(0, math.inf, integer=True)
SECONDS = Interval(0.0, math.inf)
#: A score, or +inf before any genome was scored on every scenario (never NaN).
SCORE = Interval(-math.inf, math.inf, infinite=True)
LOOP_FIELDS = {"elapsed_s": SECONDS, "last_generation_s": SECONDS, "best_so_far": SCORE}


def _first_nan(data: Any, where: str = "") -> str | None:
    """The key path of the first NaN (or -inf) in plain data, or None (without recursion)."""
    stack = [(data, where)]
    while stack:
        v, at = stack.pop()
        if isinstance(v, float) and (math.isnan(v) or v == -math.inf):
            return at or "the payload"
        if isinstance(v, dict):
            stack.extend((x, f"{at}.{k}" if at else str(k)) for k, x in v.items())
        elif isinstance(v, list):
            stack.extend((x, f"{at}[{i}]") for i, x in enumerate(v))
    return None


def check_checkpoint_values(checkpoint: dict[str, Any], settings: Any, rf: RunFolder, source: str) -> None:
    """A checkpoint body's values, checked even when its checksum matches (a body edited and
    re-signed by hand is still refused): no NaN anywhere; counters are integers in range; the
    hall of fame's entries are scored, sorted and inside the search space
    (:func:`check_checkpoint_history` then ties the generation to history.csv)."""
    nan = _first_nan(checkpoint)
    if nan:
        raise EvoError(f"{source}: {nan} is not a number (NaN or -inf); refusing to resume")
    gen = checkpoint.get("generation")
    check_value(gen, Interval(1, math.inf, integer=True), f"{source}: generation", EvoError)
    state = checkpoint["strategy"]
    check_fields(state, {"generation": COUNT, "evaluations": COUNT}, f"{source}: strategy", EvoError)
    if state.get("generation") != gen:
        raise EvoError(f"{source}: strategy.generation {show(state.get('generation'))} is not the checkpoint's "
                       f"generation {gen}; refusing to resume")
    loop = checkpoint["loop"]
    check_fields(loop, LOOP_FIELDS, f"{source}: loop", EvoError)
    check_value(loop.get("best_generation"), Interval(-1, gen - 1, integer=True), f"{source}: loop.best_generation",
                EvoError)
    hall = state.get("hall")
    if not isinstance(hall, list):
        raise EvoError(f"{source}: strategy.hall must be a list of entries, got {show(hall)}")
    last = -math.inf
    for i, e in enumerate(hall):
        where = f"{source}: strategy.hall[{i}]"
        if not (isinstance(e, list) and len(e) == 5):
            raise EvoError(f"{where} must be [score, genome, generation, index, key], got {show(e)}")
        score, genome, g, index, key = e
        check_value(score, SCORE, f"{where} score", EvoError)
        check_value(g, Interval(0, gen, integer=True), f"{where} generation", EvoError)
        check_value(index, COUNT, f"{where} index", EvoError)
        if not isinstance(key, str) or not isinstance(genome, list) or not all(is_number(v) for v in genome):
            raise EvoError(f"{where}: the genome must be a list of numbers and the key text")
        try:
            settings.space.genes.check_genome(genome)
        except EvoError as exc:
            raise EvoError(f"{where}: {exc}") from None
        if score < last:
            raise EvoError(f"{where}: score {show(score)} below the entry before it; the hall is kept sorted")
        last = score
    if "reevaluations" in state or "hall_draws" in state:   # a run with --refresh
        check_fields(state, {"reevaluations": COUNT}, f"{source}: strategy", EvoError)
        draws = state.get("hall_draws")
        if not (isinstance(draws, list) and len(draws) == len(hall)):
            raise EvoError(f"{source}: strategy.hall_draws must hold one count per hall entry, got {show(draws)}")
        for i, d in enumerate(draws):
            check_value(d, Interval(1, math.inf, integer=True), f"{source}: strategy.hall_draws[{i}]", EvoError)


def check_checkpoint_history(rf: RunFolder, checkpoint: dict[str, Any], source: str) -> None:
    """The checkpoint's generation must be the last row of history.csv up to its recorded
    length (called once that prefix's SHA-256 has been checked: :meth:`CsvLog.load`)."""
    gen = checkpoint["generation"]
    logs = checkpoint["callbacks"].get("history.csv")
    if not isinstance(logs, dict):
        raise EvoError(f"{source}: callbacks has no 'history.csv' state; refusing to resume")
    check_value(logs.get("bytes"), COUNT, f"{source}: callbacks.history.csv.bytes", EvoError)
    lines = rf.prefix("history.csv", logs["bytes"]).decode("utf-8", errors="replace").splitlines()
    header, rows = (lines[0].split(","), lines[1:]) if lines else ([], [])
    last = rows[-1].split(",", 1)[0] if rows else ""
    if len(rows) != gen or last != str(gen):
        raise EvoError(f"{source}: generation {gen}, but {rf.file('history.csv')} holds {len(rows)} generations up "
                       f"to the checkpoint (a checkpoint edited by hand?); refusing to resume")
    loop = checkpoint.get("loop")
    if rows and isinstance(loop, dict) and "best_so_far" in loop and "best_so_far" in header:
        cells = rows[-1].split(",")
        try:
            recorded = float(cells[header.index("best_so_far")])
        except (IndexError, ValueError):
            recorded = None
        best = loop["best_so_far"]
        if recorded is None or not isinstance(best, (int, float)) or isinstance(best, bool) or best != recorded:
            raise EvoError(f"{source}: loop.best_so_far {show(best)} is not the best so far {rf.file('history.csv')} "
                           f"records at generation {gen} (a checkpoint edited by hand?); refusing to resume")


class ProgressBar(Callback):
    """A tqdm bar on stderr when it is a terminal; otherwise (a log file, CI, a pipe) one plain
    line per generation, so a long run never sits silent (issue 25)."""

    def __init__(self, total: int, desc: str, enabled: bool) -> None:
        self.total, self.desc, self.enabled = total, desc, enabled
        self.bar: Any = None
        self.lines = False

    def on_start(self, loop: RunLoop) -> None:
        from tqdm import tqdm

        tty = sys.stderr.isatty()
        self.lines = self.enabled and not tty
        self.bar = tqdm(total=self.total, initial=loop.strategy.generation, file=sys.stderr, unit="gen",
                        desc=self.desc, disable=not (self.enabled and tty), dynamic_ncols=True)

    def on_generation(self, loop: RunLoop, gen: Generation) -> None:
        self.bar.update(1)
        self.bar.set_postfix(best=f"{loop.best_so_far:.4f}")
        if self.lines:
            print(f"{self.desc}: generation {gen.number}/{self.total}, best so far {loop.best_so_far:.4f}, "
                  f"{loop.elapsed:.0f} s", file=sys.stderr, flush=True)

    def on_end(self, loop: RunLoop) -> None:
        if self.bar is not None:
            self.bar.close()


class OnGeneration(Callback):
    """Calls ``fn(generation_number)`` after each generation (tests, embedding)."""

    def __init__(self, fn: Callable[[int], None]) -> None:
        self.fn = fn

    def on_generation(self, loop: RunLoop, gen: Generation) -> None:
        self.fn(gen.number)
