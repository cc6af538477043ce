"""A validation set that picks what ``evo export`` takes from the hall of fame (issue 28
item 2; docs/search.md "Validation"; SPEC §6).

A run with ``--validation N`` (N scenarios per regime of the ``validation`` set, of the run's
scenario duration; ``+gyro`` when the run trains with gyros) re-scores its hall of fame on
them: every ``--validation-every G`` generations and at the run's last generation, each hall
entry not scored yet is scored with the run's objective and aggregate, through the run's own
workers. The search never sees these scores, so a run's evaluations, hall of fame and best.toml
are those of the same run without validation, bit for bit. ``validation.csv`` (rank, score,
validation, generation, index, genes; rewritten atomically at each validation point) holds the
hall as it was at the last one with each entry's validation score, and ``evo export`` without
``--rank`` takes its entry best on validation (:func:`validation_pick`; ties: the better
training rank). The scores already known are part of the checkpoint, so a resumed run writes
the same file.

``--validation-patience K`` (a stopping criterion, like ``--stagnation`` on the training
score) ends the run at the validation point that is the K-th in a row whose pick is no better
than the best pick so far: the search has stopped finding configs that generalise better.
The best and the count are in the checkpoint, so a killed run resumes to the same stop; the
run's files are then those of the same run without patience cut at that generation.

The validation seeds must be disjoint from the training and held-out sets'
(:func:`check_disjoint`, naming the scenarios they share).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

from evo.atomic import atomic_write_text
from evo.errors import EvoError, ScenarioError
from evo.fitness.scenario import ScenarioSpec
from evo.fitness.scenarios import GYRO_SUFFIX, scenario_set, shared_seeds, split_set
from evo.schema import check_value, is_number, show
from evo.search.callbacks import COUNT, SCORE
from evo.search.faults import kill_point
from evo.search.folder import RunFolder, csv_line
from evo.search.loop import Callback, Generation, RunLoop
from evo.search.settings import RunSettings, training_specs

FILE = "validation.csv"
#: Held-out scenarios per arm variant a validation set is checked against: every seed the
#: held-out set of a regime has (100 per variant, 3 variants).
HELDOUT_REACH = 100


def validation_columns(genes: Sequence[str]) -> list[str]:
    return ["rank", "score", "validation", "generation", "index", *genes]


def validation_specs(settings: RunSettings) -> list[ScenarioSpec]:
    """The run's validation scenarios: ``settings.validation`` per regime (none when 0)."""
    if not settings.validation:
        return []
    name = "validation" + (GYRO_SUFFIX if split_set(settings.scenario_set)[1] else "")
    return [s for r in settings.regimes
            for s in scenario_set(name, r, count=settings.validation, duration=settings.scenario_duration,
                                  dt=settings.dt)]


def check_disjoint(settings: RunSettings) -> None:
    """One :class:`ScenarioError` naming the scenarios when the validation set shares a seed
    with the run's training set or with its regimes' held-out set."""
    val = validation_specs(settings)
    if not val:
        return
    held = [s for r in settings.regimes for s in scenario_set("heldout", r, count=HELDOUT_REACH, duration=1.0)]
    for other, what in ((training_specs(settings), "training"), (held, "held-out")):
        shared = shared_seeds(val, other)
        if shared:
            pairs = ", ".join(f"{a} = {b}" for a, b in shared[:3]) + (", ..." if len(shared) > 3 else "")
            raise ScenarioError(f"--validation {settings.validation}: {len(shared)} validation scenario(s) share "
                                f"their seed with the {what} set ({pairs}); refusing a validation set that is not "
                                f"disjoint (give a smaller --validation or --scenarios-count)")


class Validation(Callback):
    """Scores the hall of fame on the validation set at each validation point and writes
    ``validation.csv`` (see the module docstring).

    Args:
        folder: the run folder.
        settings: the run's settings (``validation``, ``validation_every``).
        score: genomes -> their validation scores, in order.
    """

    name = "validation"

    def __init__(self, folder: RunFolder, settings: RunSettings,
                 score: Callable[[list[Sequence[float]]], list[float]]) -> None:
        self.folder, self.settings, self.score = folder, settings, score
        self.scores: dict[str, float] = {}
        self.best = math.inf   # the best pick's validation score so far
        self.stale = 0         # validation points since it last improved

    def load(self, loop: RunLoop, state: dict[str, Any]) -> None:
        where = f"{self.folder.file('checkpoint.json')}: callbacks.validation"
        pairs = state.get("scores") if isinstance(state, dict) else None
        if not isinstance(pairs, list):
            raise EvoError(f"{where} must hold a list 'scores'; refusing to resume")
        scores = {}
        for i, pair in enumerate(pairs):
            if not (isinstance(pair, list) and len(pair) == 2 and isinstance(pair[0], str) and is_number(pair[1])):
                raise EvoError(f"{where}.scores[{i}] must be [key, score], got {show(pair)}; refusing to resume")
            check_value(pair[1], SCORE, f"{where}.scores[{i}]", EvoError)
            scores[pair[0]] = float(pair[1])
        # A checkpoint from before patience existed has neither: the pick is then recomputed
        # from the scores at the next point, which is where such a run's count starts.
        best, stale = state.get("best", math.inf), state.get("stale", 0)
        check_value(best, SCORE, f"{where}.best", EvoError)  # +inf before the first validation point
        check_value(stale, COUNT, f"{where}.stale", EvoError)
        self.scores, self.best, self.stale = scores, float(best), int(stale)

    def stop_reason(self) -> str | None:
        """Why the run stops on validation (None: it goes on)."""
        k = self.settings.validation_patience
        if k and self.stale >= k:
            return (f"validation: no better validation score than {self.best:.6g} in {self.stale} validation "
                    f"point{'s' if self.stale != 1 else ''}")
        return None

    def on_start(self, loop: RunLoop) -> None:
        if loop.reason is None:  # a resumed run that had stopped on validation stays stopped
            loop.reason = self.stop_reason()

    def due(self, loop: RunLoop, gen: Generation) -> bool:
        """A validation point: every ``validation_every`` generations and the run's last."""
        return gen.number % self.settings.validation_every == 0 or loop.reason is not None

    def on_generation(self, loop: RunLoop, gen: Generation) -> None:
        if not self.due(loop, gen):
            return
        entries = loop.strategy.hall.entries
        todo = [e for e in entries if e.key not in self.scores]
        if todo:
            for e, v in zip(todo, self.score([e.genome for e in todo])):
                self.scores[e.key] = math.inf if math.isnan(v) else float(v)
        self.scores = {e.key: self.scores[e.key] for e in entries}   # only the hall's: memory stays flat
        pick = min(self.scores.values(), default=math.inf)
        if pick < self.best:
            self.best, self.stale = pick, 0
        else:
            self.stale += 1
        if loop.reason is None:  # before the checkpoint callback, which records why the run ended
            loop.reason = self.stop_reason()
        lines = [csv_line(validation_columns(self.settings.space.genes.names))]
        for rank, e in enumerate(entries, start=1):
            lines.append(csv_line([rank, e.score, self.scores[e.key], e.generation, e.index, *e.genome]))
        atomic_write_text(self.folder.file(FILE), "".join(lines))
        kill_point("after-validation", gen.number)

    def state(self) -> dict[str, Any]:
        return {"scores": [[k, v] for k, v in self.scores.items()], "best": self.best, "stale": self.stale}


def read_validation(rf: RunFolder, genes: Any) -> list[dict[str, Any]]:
    """``validation.csv``'s rows (rank, score, validation, generation, index, genome), each
    checked: the columns of the run's space, numbers, ranks in order, finite training scores
    and genomes inside the space."""
    path = rf.file(FILE)
    if not path.is_file():
        raise EvoError(f"{rf.path}: the run validates (--validation) but has no {FILE} yet (no validation point "
                       f"reached); resume it, or export a training rank with --rank K")
    table = rf.read_csv(FILE)
    want = validation_columns(genes.names)
    if not table or table[0] != want:
        raise EvoError(f"{path}: line 1: columns do not match the run's search space")
    out = []
    for line, row in enumerate(table[1:], start=2):
        if len(row) != len(want):
            raise EvoError(f"{path}: line {line}: {len(row)} fields, the header has {len(want)}")
        try:
            rank, score, val, gen, index = int(row[0]), float(row[1]), float(row[2]), int(row[3]), int(row[4])
            genome = [float(v) for v in row[5:]]
        except ValueError:
            raise EvoError(f"{path}: line {line}: rank, generation and index must be integers and scores and genes "
                           f"numbers") from None
        if rank != line - 1 or not math.isfinite(score) or math.isnan(val) or not all(map(math.isfinite, genome)):
            raise EvoError(f"{path}: line {line}: rank {row[0]}, score {row[1]}, validation {row[2]}: not a row evo writes")
        try:
            genes.check_genome(genome)
        except EvoError as exc:
            raise EvoError(f"{path}: line {line}: {exc}") from None
        out.append({"rank": rank, "score": score, "validation": val, "generation": gen, "index": index,
                    "genome": genome})
    if not out:
        raise EvoError(f"{path}: no rows")
    return out


def check_against_checkpoint(rf: RunFolder, settings: RunSettings, rows: list[dict[str, Any]]) -> None:
    """Each row's validation score equal to the one the checkpoint holds for its config (when
    it holds one: a kill between the file and the checkpoint leaves newer rows), so an edited
    validation score is refused."""
    if not rf.exists("checkpoint.json"):
        return
    state = rf.read_checkpoint().get("callbacks", {}).get("validation", {})
    known = {k: v for k, v in state.get("scores", []) if isinstance(k, str)} if isinstance(state, dict) else {}
    for r in rows:
        v = known.get(settings.space.key(r["genome"]))
        if v is not None and float(v) != r["validation"]:
            raise EvoError(f"{rf.file(FILE)}: line {r['rank'] + 1}: validation score {r['validation']!r} is not the "
                           f"{float(v)!r} its checkpoint recorded (an edited score?); refusing to trust it")


def validation_pick(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The row best on validation (ties: the better training rank)."""
    return min(rows, key=lambda r: (r["validation"], r["rank"]))
