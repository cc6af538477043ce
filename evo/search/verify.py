"""A run folder's result files checked against each other before ``evo export`` and ``evo
compare`` trust them (issue 26 item 4; docs/reliability.md "What each reader checks").

Each file is first checked on its own (settings through :mod:`evo.schema`, the hall of fame's
types, ranks, finite scores and genomes inside the space in
:meth:`~evo.search.folder.RunFolder.hall_of_fame`). Then:

- **settings**: when the run has a checkpoint, its settings digest must be the digest of
  settings.toml as it is now (hand-edited result settings would decode the genomes in another
  space or label them with another objective);
- **hall of fame**: its scores never decrease by rank, and every row is an evaluation of
  evaluations.csv (the same generation, index, genome and score, bit for bit, as both are
  written with ``repr``), so an edited score or genome is refused; in a run with
  ``--refresh`` the score may instead be the entry's mean over the draws it saw, recomputed
  from rescores.csv with the hall's own arithmetic;
- **best.toml**: the configuration of rank 1, decoded with the run's space, with rank 1's
  score in its provenance.

``evo export`` needs all of them; ``evo compare`` checks them whenever the run has a hall of
fame (a folder made by hand around a best.toml is compared as that file alone).
Every refusal is one :class:`~evo.errors.EvoError` line naming the file and line.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from evo.errors import EvoError
from evo.search.base import running_mean
from evo.search.folder import RESCORE_COLUMNS, RunFolder

__all__ = ["verified_hall", "check_settings_digest", "check_hall_against_evaluations", "check_rows_against_evaluations",
           "check_best_toml"]


def check_settings_digest(rf: RunFolder, settings: Any) -> None:
    """settings.toml must be the settings the checkpoint (if any) was written under."""
    if not rf.exists("checkpoint.json"):
        return
    digest = rf.read_checkpoint().get("settings_digest")
    if digest != settings.digest():
        raise EvoError(f"{rf.file('settings.toml')}: not the settings its checkpoint was written under "
                       f"(hand-edited result settings, or another run's file); refusing to trust the run's results")


def check_hall_against_evaluations(rf: RunFolder, settings: Any, rows: list[dict[str, Any]]) -> None:
    """Hall-of-fame scores sorted, and each row one of evaluations.csv's, bit for bit."""
    check_rows_against_evaluations(rf, settings, rows, "hall_of_fame.csv")


def check_rows_against_evaluations(rf: RunFolder, settings: Any, rows: list[dict[str, Any]], name: str) -> None:
    """Rows of a ranked file (``name``: hall_of_fame.csv, validation.csv) sorted by training
    score, and each one of evaluations.csv's (generation, index, genome, score), bit for bit."""
    path = rf.file(name)
    for line, (a, b) in enumerate(zip(rows, rows[1:]), start=3):
        if b["score"] < a["score"]:
            raise EvoError(f"{path}: line {line}: score {b['score']!r} below rank {a['rank']}'s {a['score']!r}; "
                           f"the hall of fame is sorted by score")
    wanted: dict[tuple[int, int], dict[str, Any]] = {}
    for r in rows:  # an evaluation is in the hall once; a second row with its key could vouch for nothing
        key = (r["generation"], r["index"])
        if key in wanted:
            raise EvoError(f"{path}: line {r['rank'] + 1}: rank {r['rank']} names generation {key[0]}, index {key[1]} "
                           f"as rank {wanted[key]['rank']} does; each evaluation is in the hall of fame once")
        wanted[key] = r
    names = settings.space.genes.names
    table = rf.read_csv("evaluations.csv")
    if not table:
        raise EvoError(f"{rf.file('evaluations.csv')}: empty; the hall of fame has nothing to be checked against")
    header = table[0]
    if header[:2] != ["generation", "index"] or "score" not in header:
        raise EvoError(f"{rf.file('evaluations.csv')}: line 1: not the columns evo writes")
    genes = [header.index(n) for n in names if n in header]
    score_at = header.index("score")
    if len(genes) != len(names):
        raise EvoError(f"{rf.file('evaluations.csv')}: line 1: columns do not match the run's search space")
    rescores = read_rescores(rf) if getattr(settings, "refresh", 0) else None
    found: set[tuple[int, int]] = set()
    for fields in table[1:]:
        try:
            key = (int(fields[0]), int(fields[1]))
        except (ValueError, IndexError):
            continue  # a malformed row cannot vouch for any hall-of-fame row
        row = wanted.get(key)
        if row is None:
            continue
        try:
            same = float(fields[score_at]) == row["score"] and [float(fields[i]) for i in genes] == row["genome"]
        except (ValueError, IndexError):
            same = False
        if not same and rescores is not None and key in rescores:
            # a run with --refresh: the hall holds the mean over the draws the entry saw so far
            try:
                same = [float(fields[i]) for i in genes] == row["genome"] and \
                    row["score"] in held_means(float(fields[score_at]), rescores[key])
            except (ValueError, IndexError):
                same = False
        if same:
            found.add(key)
    for r in rows:
        if (r["generation"], r["index"]) not in found:
            raise EvoError(f"{path}: line {r['rank'] + 1}: rank {r['rank']} (generation {r['generation']}, index "
                           f"{r['index']}, score {r['score']!r}) is not an evaluation of {rf.file('evaluations.csv')} "
                           f"(an edited score or genome?); refusing to trust it")


def read_rescores(rf: RunFolder) -> dict[tuple[int, int], list[float]]:
    """rescores.csv of a run with --refresh: each hall entry's scores on later draws, by
    (generation, index) where it was first evaluated, in the order they were told."""
    path = rf.file("rescores.csv")
    if not rf.exists("rescores.csv"):
        raise EvoError(f"{path}: missing; a run with --refresh records its hall of fame's scores on each new draw "
                       f"there, and its hall cannot be checked without it")
    table = rf.read_csv("rescores.csv")
    if not table or table[0] != list(RESCORE_COLUMNS):
        raise EvoError(f"{path}: line 1: not the columns evo writes ({','.join(RESCORE_COLUMNS)})")
    out: dict[tuple[int, int], list[float]] = {}
    for line, fields in enumerate(table[1:], start=2):
        try:
            _gen, _draw, g, i, score = (int(fields[0]), int(fields[1]), int(fields[2]), int(fields[3]),
                                         float(fields[4]))
        except (ValueError, IndexError):
            raise EvoError(f"{path}: line {line}: not a row evo writes (generation, draw, of_generation, of_index, "
                           f"score)") from None
        out.setdefault((g, i), []).append(score)
    return out


def held_means(first: float, later: list[float]) -> set[float]:
    """Every score the hall held for an entry: its evaluation's, then its running mean after
    each later draw (:func:`evo.search.base.running_mean`, the hall's own arithmetic)."""
    means, m = {first}, first
    for n, v in enumerate(later, start=1):
        m = running_mean(m, n, v)
        means.add(m)
    return means


def check_best_toml(rf: RunFolder, settings: Any, rows: list[dict[str, Any]], config: Any) -> None:
    """best.toml (loaded as ``config``) must be rank 1's configuration with rank 1's score."""
    path = rf.file("best.toml")
    if not rows:
        raise EvoError(f"{rf.file('hall_of_fame.csv')}: no rows, but the run has a best.toml")
    best = rows[0]
    decoded = settings.space.decode(best["genome"])
    if replace(config, provenance=()) != replace(decoded, provenance=()):
        raise EvoError(f"{path}: not the configuration of rank 1 of {rf.file('hall_of_fame.csv')} "
                       f"(an edited best.toml?); refusing to trust it")
    score = dict(getattr(config, "provenance", ())).get("score")
    try:
        same = score is not None and math.isfinite(float(score)) and float(score) == best["score"]
    except ValueError:
        same = False
    if not same:
        raise EvoError(f"{path}: provenance score {score!r} is not rank 1's score {best['score']!r} in "
                       f"{rf.file('hall_of_fame.csv')}; refusing to trust it")


def verified_hall(rf: RunFolder) -> tuple[Any, list[dict[str, Any]]]:
    """The run's settings and hall-of-fame rows, each checked as the module docstring says."""
    settings = rf.settings()
    check_settings_digest(rf, settings)
    rows = rf.hall_of_fame(settings.space.genes)
    check_hall_against_evaluations(rf, settings, rows)
    return settings, rows
