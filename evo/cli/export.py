"""``evo export``: write a configuration from a run's hall of fame as a file the estimator
and the live tools load as is, with its provenance (SPEC §1: "Tuned configurations are
exported as files that the live tools load"; docs/search.md "Export"). A run with
``--validation`` exports, unless ``--rank`` is given, its validation pick (issue 28 item 2,
:mod:`evo.search.validation`): the entry of ``validation.csv`` best on validation, checked
against evaluations.csv as the hall of fame is."""

from __future__ import annotations

import argparse
import datetime as dt
import subprocess
import sys
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

from evo import __version__
from evo.errors import EvoError
from evo.atomic import atomic_write_text
from evo.estimator.registry import config_from_dict, dumps_config
from evo.outputs import output_file, run_folder
from evo.search.folder import RunFolder
from evo.search.validation import check_against_checkpoint, read_validation, validation_pick
from evo.search.verify import check_rows_against_evaluations, verified_hall
from evo.fitness.scenarios import split_set
from evo.search.settings import REGIMELESS_SETS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export", help="write a run's best (or K-th best) configuration as an estimator config file",
        description="Read runs/NAME/hall_of_fame.csv, decode the genome of rank K with the run's search space and "
                    "write it as an estimator configuration (TOML, atomically) with its provenance: run, rank, "
                    "generation, score, objective, regimes, scenario set, evo version, git commit and date.",
        epilog="Example: evo export runs/slow -o runs/evolved/slow.toml",
    )
    p.add_argument("run_folder", metavar="RUN", help="a run folder written by evo evolve")
    p.add_argument("--rank", type=int, metavar="K",
                   help="hall-of-fame rank by training score, 1 = best (default: 1; for a run with --validation, "
                        "the entry best on validation)")
    p.add_argument("-o", "--output", required=True, metavar="FILE.toml", help="the config file to write")
    p.add_argument("--force", action="store_true", help="replace the config file if it exists (default: refuse)")
    p.set_defaults(run=run)


def git_commit(cwd: Path | None = None) -> str:
    """The repository's HEAD commit, or "" when there is no git or no repository."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10,
                             cwd=cwd or Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def exported_config(folder: Path, rank: int | None = None) -> Any:
    """The config of hall-of-fame rank ``rank`` of a run (None: rank 1, or for a run with
    validation its validation pick), with provenance."""
    rf = RunFolder(folder)
    settings, rows = verified_hall(rf)  # settings, hall and evaluations checked against each other
    codec = settings.space
    source, chosen = "hall_of_fame.csv", {}
    if rank is None and settings.validation:
        vrows = read_validation(rf, settings.space.genes)
        check_rows_against_evaluations(rf, settings, vrows, "validation.csv")
        check_against_checkpoint(rf, settings, vrows)
        row = validation_pick(vrows)
        rank, source = row["rank"], "validation.csv"
        chosen = {"selected_by": "validation", "validation_score": repr(row["validation"]),
                  "validation_scenarios": f"{settings.validation} x {settings.scenario_duration:g} s per regime"}
    else:
        rank = 1 if rank is None else rank
        if rank < 1 or rank > len(rows):
            raise EvoError(f"{rf.file('hall_of_fame.csv')}: rank {rank} asked, the hall of fame holds ranks 1..{len(rows)}")
        row = rows[rank - 1]
    try:
        config = codec.decode(row["genome"])
    except EvoError as exc:
        raise EvoError(f"{rf.file(source)}: line {rank + 1}: {exc}") from None
    trained = settings.scenario_set if split_set(settings.scenario_set)[0] in REGIMELESS_SETS else ",".join(settings.regimes)
    provenance = {
        "family": settings.estimator,
        "run": settings.name, "rank": str(rank), "generation": str(row["generation"]), "score": repr(row["score"]),
        "objective": settings.objective, "aggregate": settings.aggregate, "regimes": trained,
        "scenario_set": settings.scenario_set,
        "scenarios": f"{settings.scenarios_count} x {settings.scenario_duration:g} s per regime",
        "evo_version": __version__, "git_commit": git_commit() or "unknown",
        "date": dt.datetime.now(dt.timezone.utc).replace(microsecond=0).isoformat(),
        **chosen,
    }
    return replace(config, provenance=tuple(provenance.items()))


def generations_written(rf: RunFolder) -> int:
    """The last whole generation in the run's history.csv (0 before the first)."""
    rows = rf.read_csv("history.csv")
    if not rows or "generation" not in rows[0]:
        return 0
    col = rows[0].index("generation")
    return max((int(r[col]) for r in rows[1:] if len(r) > col and r[col].isdigit()), default=0)


def run(args: argparse.Namespace) -> int:
    # never a file of the run read (settings.toml, best.toml, ...); runs/NAME/best_export.toml is fine
    out = output_file(args.output, (".toml",), folders=(run_folder(args.run_folder),), force=args.force)
    config = exported_config(Path(args.run_folder), args.rank)
    rf = RunFolder(args.run_folder)
    if rf.is_locked():  # the hall of fame still grows: what is exported is the best so far, and says so
        written = generations_written(rf)
        print(f"evo export: warning: {rf.path} is still running (generation {written} written so far); "
              f"exporting its best so far", file=sys.stderr)
        config = replace(config, provenance=config.provenance + (("while_running", f"generation {written}"),))
    prov = dict(config.provenance)
    text = dumps_config(config, header=f"Evolved configuration: run '{prov['run']}', rank {prov['rank']}, "
                                       f"{prov['objective']} {float(prov['score']):.6f} on {prov['regimes']}.\n"
                                       f"Written by evo export.")
    config_from_dict(tomllib.loads(text), str(out))  # what we write must load as is: checked before writing
    atomic_write_text(out, text)
    picked = (f", best on validation: {float(prov['validation_score']):.6f}"
              if prov.get("selected_by") == "validation" else "")
    print(f"wrote {out} (run {prov['run']}, rank {prov['rank']}, generation {prov['generation']}, "
          f"score {float(prov['score']):.6f}{picked})")
    return 0
