"""``evo evolve``: evolve estimator settings for a regime, or across regimes, in a run folder
that can be resumed (thesis: "Finding optimal algorithm settings"; SPEC §6;
docs/search.md "Run folders")."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from evo.errors import EvoError
from evo.fitness.fitness import AGGREGATES
from evo.search.parallel import BACKENDS
from evo.search.run import (
    RUN_REGIMES, STRATEGIES, RunSettings, create_run, read_checkpoint, read_settings, run_search,
    write_settings,
)
from evo.search.space import DEFAULT_SPACE, load_space

#: Options that only change how (and how long) a run executes; a resume may change them.
EXECUTION = ("n_jobs", "backend", "scheduler", "generations", "time_budget", "stagnation")
#: Options fixed by a run's settings.toml once it has started.
FIXED = ("regime", "population", "seed", "objective", "aggregate", "scenarios_count", "scenario_duration",
         "scenario_set", "space", "strategy", "elite", "tournament", "no_handset_seeds", "name")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evolve", help="evolve estimator settings with a genetic algorithm (resumable runs)",
        description="Search estimator settings that minimise the objective on the training scenarios of a regime "
                    "(or, with --regime all, the mean or worst over fast, medium and slow). Writes runs/NAME/ "
                    "(settings.toml, history.csv, evaluations.csv, hall_of_fame.csv, best.toml, checkpoint.pkl); "
                    "an interrupted run continues with --resume runs/NAME and ends exactly as an uninterrupted "
                    "one would.",
        epilog="Example: evo evolve --regime slow --name slow --generations 20 --population 24 --n-jobs 2",
    )
    p.add_argument("--name", help="the run's folder name under --runs-dir")
    p.add_argument("--resume", metavar="FOLDER", help="continue the run in FOLDER")
    p.add_argument("--regime", help=f"{', '.join(RUN_REGIMES)} (default: all)")
    p.add_argument("--generations", type=int, help="stop after this many generations (default: 60)")
    p.add_argument("--population", type=int, help="individuals per generation (default: 32)")
    p.add_argument("--elite", type=int, help="best individuals kept unchanged each generation (default: 2)")
    p.add_argument("--tournament", type=int, help="tournament size (default: 3)")
    p.add_argument("--strategy", help=f"search strategy: {', '.join(STRATEGIES)} (default: ga)")
    p.add_argument("--seed", type=int, help="the search's seed (default: 1)")
    p.add_argument("--no-handset-seeds", action="store_true", default=None,
                   help="do not put the hand-set configurations in the first generation")
    p.add_argument("--objective", help="QUANTITY_STATISTIC to minimise (default: positions_mae)")
    p.add_argument("--aggregate", help=f"how regimes combine with --regime all: {', '.join(AGGREGATES)} (default: mean)")
    p.add_argument("--scenarios", dest="scenario_set",
                   help="training scenario set: train, train-noisy (held-out noise model), sweep, mocap, train-live "
                        "(simulated live units: 100 Hz, 10-bit, tick resampling) or logs (with --logs-dir) "
                        "(default: train)")
    p.add_argument("--logs-dir", help="logs set only: a folder of sessions registered with 'evo align --save'")
    p.add_argument("--scenarios-count", type=int, help="scenarios per regime (default: 3)")
    p.add_argument("--scenario-duration", type=float, metavar="S", help="seconds per scenario (default: 60)")
    p.add_argument("--space", metavar="FILE", help="a search-space TOML file (default: the built-in space)")
    p.add_argument("--time-budget", type=float, metavar="S",
                   help="stop before a generation would end past S seconds of run time (default: none)")
    p.add_argument("--stagnation", type=int, metavar="G", help="stop after G generations without improvement (default: 15; 0: never)")
    p.add_argument("--n-jobs", type=int, help="worker processes (default: 2)")
    p.add_argument("--backend", help=f"{', '.join(BACKENDS)} (default: loky)")
    p.add_argument("--scheduler", metavar="ADDR", help="dask scheduler address (with --backend dask; "
                                                       "default: a local cluster of --n-jobs workers)")
    p.add_argument("--runs-dir", default="runs", metavar="DIR", help="where run folders go (default: runs)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    p.set_defaults(run=run)


def _new_settings(args: argparse.Namespace) -> RunSettings:
    if not args.name:
        raise EvoError("give --name NAME for a new run, or --resume FOLDER")
    space = load_space(args.space) if args.space else DEFAULT_SPACE
    given = {k: getattr(args, k) for k in ("regime", "population", "seed", "objective", "aggregate",
                                           "scenarios_count", "scenario_duration", "scenario_set", "strategy",
                                           "elite", "tournament", "generations", "time_budget", "stagnation",
                                           "n_jobs", "backend", "scheduler", "logs_dir")
             if getattr(args, k) is not None}
    if args.no_handset_seeds:
        given["seed_handset"] = False
    return RunSettings(name=args.name, space=space, **given)


def _resumed_settings(args: argparse.Namespace) -> tuple[Path, RunSettings]:
    folder = Path(args.resume)
    settings = read_settings(folder)
    fixed = [k for k in FIXED if getattr(args, k, None) is not None]
    if fixed:
        opts = ", ".join("--" + k.replace("_", "-") for k in fixed)
        raise EvoError(f"{folder}: {opts} cannot change on --resume (fixed by {folder / 'settings.toml'})")
    changes = {k: getattr(args, k) for k in EXECUTION if getattr(args, k) is not None}
    return folder, replace(settings, **changes)


def run(args: argparse.Namespace) -> int:
    if args.resume and args.name:
        raise EvoError("give either --name (a new run) or --resume (an existing one), not both")
    if args.resume:
        folder, settings = _resumed_settings(args)
        # Refuse a missing or damaged checkpoint before anything in the folder is touched.
        read_checkpoint(folder / "checkpoint.pkl")
        if settings != read_settings(folder):
            write_settings(folder, settings)   # new stopping/execution settings only
    else:
        settings = _new_settings(args)
        folder = create_run(settings, args.runs_dir)
    outcome = run_search(folder, settings, progress=not args.quiet)
    if not args.quiet:
        print(f"{folder}: {outcome.generations} generations, {outcome.evaluations} evaluations, "
              f"best {settings.objective} {outcome.best:.6f} ({outcome.reason})")
        print(f"best config: {folder / 'best.toml'}; export with: evo export {folder} -o FILE.toml")
    return 0
