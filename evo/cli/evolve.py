"""``evo evolve``: evolve estimator settings for a regime, or across regimes, in a run folder
that can be resumed (thesis: "Finding optimal algorithm settings"; SPEC §6;
docs/search.md "Run folders"). The strategies' flags come from their declared parameters."""

from __future__ import annotations

import argparse
import textwrap
from dataclasses import replace

from evo.errors import EvoError
from evo.estimator.registry import DEFAULT_FAMILY, load_space, searchable_families
from evo.fitness.fitness import AGGREGATES
from evo.search.folder import RunFolder
from evo.search.parallel import BACKENDS
from evo.search.racing import RULES
from evo.search.registry import DEFAULT_STRATEGY, STRATEGIES, all_parameters, get_strategy
from evo.search.run import create_run, discard_unstarted, run_search
from evo.search.settings import EXECUTION, RUN_REGIMES, RunSettings

#: Run settings given by flags of the same name.
RUN_FLAGS = ("estimator", "regime", "seed", "objective", "aggregate", "scenarios_count", "scenario_duration",
             "scenario_set", "logs_dir", "strategy", "generations", "time_budget", "stagnation", "n_jobs", "backend", "scheduler",
             "racing", "racing_keep", "validation", "validation_every", "validation_patience", "refresh")


def register(sub: argparse._SubParsersAction) -> None:
    strategies = "\n".join(f"  {n:<8} {cls.summary}" for n, cls in STRATEGIES.items())
    p = sub.add_parser(
        "evolve", help="evolve estimator settings with a genetic algorithm (resumable runs)",
        description=textwrap.fill(
            "Search estimator settings that minimise the objective on the training scenarios of a regime "
            "(or, with --regime all, the mean or worst over fast, medium and slow). Writes runs/NAME/ "
            "(settings.toml, history.csv, evaluations.csv, hall_of_fame.csv, best.toml, checkpoint.json); "
            "an interrupted run continues with --resume runs/NAME and ends exactly as an uninterrupted "
            "one would.", 79),
        epilog=f"strategies (--strategy; docs/search.md says when to pick which):\n{strategies}\n\n"
               "Example: evo evolve --regime slow --name slow --generations 20 --population 24 --n-jobs 2",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--name", help="the run's folder name under --runs-dir")
    p.add_argument("--resume", metavar="FOLDER", help="continue the run in FOLDER")
    p.add_argument("--estimator", help=f"estimator family to tune: {', '.join(searchable_families())} "
                                       f"(default: {DEFAULT_FAMILY})")
    p.add_argument("--regime", help=f"{', '.join(RUN_REGIMES)} (default: all)")
    p.add_argument("--generations", type=int, help="stop after this many generations (default: 60)")
    p.add_argument("--strategy", help=f"search strategy: {', '.join(STRATEGIES)} (default: {DEFAULT_STRATEGY}; "
                                      f"each is listed below)")
    p.add_argument("--seed", type=int, help="the search's seed (default: 1)")
    p.add_argument("--no-handset-seeds", action="store_true", default=None,
                   help="do not put the hand-set configurations in the first generation")
    p.add_argument("--objective", help="QUANTITY_STATISTIC to minimise, raw (positions_mae, tip_mse, ...) or "
                                       "heading-aligned by one turn per stream, per 2-s window or per frame "
                                       "(stream_aligned_positions_mae, window_aligned_positions_mae, "
                                       "aligned_positions_mae; docs/model.md) (default: positions_mae)")
    p.add_argument("--aggregate", help=f"how regimes combine with --regime all: {', '.join(AGGREGATES)} (default: mean)")
    p.add_argument("--scenarios", dest="scenario_set",
                   help="training scenario set: train, train-noisy (held-out noise model), sweep, mocap, train-live "
                        "(simulated live units: 100 Hz, 10-bit, tick resampling) or logs (with --logs-dir); "
                        "add +gyro (train+gyro) for a MotionPlus on each unit, a calibration lead-in and the "
                        "space's gyro genes (default: train)")
    p.add_argument("--logs-dir", help="logs set only: a folder of sessions registered with 'evo align --save'")
    p.add_argument("--scenarios-count", type=int, help="scenarios per regime (default: 6)")
    p.add_argument("--scenario-duration", type=float, metavar="S", help="seconds per scenario (default: 30)")
    p.add_argument("--space", metavar="FILE", help="a search-space TOML file (default: the family's built-in space)")
    p.add_argument("--time-budget", type=float, metavar="S",
                   help="stop before a generation would end past S seconds of run time (default: none)")
    p.add_argument("--stagnation", type=int, metavar="G", help="stop after G generations without improvement (default: 15; 0: never)")
    p.add_argument("--racing", help=f"score candidates a scenario rung at a time and stop the hopeless: "
                                    f"{', '.join(RULES)}; halving keeps the better --racing-keep after each rung, "
                                    f"bound stops one whose lower bound cannot enter the hall of fame "
                                    f"(default: halving; docs/search.md 'Racing')")
    p.add_argument("--racing-keep", type=float, metavar="F",
                   help="halving: the fraction that goes on after each rung (default: 0.5)")
    p.add_argument("--validation", type=int, metavar="N",
                   help="re-score the hall of fame on N validation scenarios per regime (seeds disjoint from train "
                        "and held-out); evo export then takes the entry best on validation (default: 3 on a train "
                        "or train-noisy set with at least --validation-every generations, else 0; 0: off; "
                        "docs/search.md 'Validation')")
    p.add_argument("--validation-every", type=int, metavar="G",
                   help="validate the hall of fame every G generations and at the last (default: 5)")
    p.add_argument("--validation-patience", type=int, metavar="K",
                   help="stop once K validation points in a row found no better validation score (default: 0, "
                        "never; a resume may change it)")
    p.add_argument("--refresh", type=int, metavar="K",
                   help="draw the training scenarios afresh (new seeds, same set) every K generations, scoring the "
                        "hall of fame again on each new draw (default: 0, off; docs/search.md 'Refresh')")
    p.add_argument("--n-jobs", type=int, help="worker processes (default: 2)")
    p.add_argument("--backend", help=f"{', '.join(BACKENDS)} (default: loky)")
    p.add_argument("--scheduler", metavar="ADDR", help="dask scheduler address (with --backend dask; "
                                                       "default: a local cluster of --n-jobs workers)")
    p.add_argument("--runs-dir", default="runs", metavar="DIR", help="where run folders go (default: runs)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    g = p.add_argument_group("strategy parameters (each applies to the strategies named)")
    for name, decls in all_parameters().items():
        owner, param = decls[0]
        per = ", ".join(f"{s}: {'derived' if p.default is None else p.default}" for s, p in decls)
        g.add_argument("--" + name.replace("_", "-"), dest=f"param_{name}", type=param.type, metavar="V",
                       help=f"{param.help} (default {per})")
    p.set_defaults(run=run)


def _given_params(args: argparse.Namespace) -> dict:
    return {k[len("param_"):]: v for k, v in vars(args).items() if k.startswith("param_") and v is not None}


def _new_settings(args: argparse.Namespace) -> RunSettings:
    if not args.name:
        raise EvoError("give --name NAME for a new run, or --resume FOLDER")
    given = {k: getattr(args, k) for k in RUN_FLAGS if getattr(args, k) is not None}
    if args.no_handset_seeds:
        given["seed_handset"] = False
    if args.validation_every is not None and args.validation == 0:
        raise EvoError("--validation-every goes with validation (--validation N, N > 0: the number of validation "
                       "scenarios per regime)")
    family = given.get("estimator", DEFAULT_FAMILY)
    params = _given_params(args)
    cls = get_strategy(given.get("strategy", DEFAULT_STRATEGY))
    declared = {p.name for p in cls.parameters}
    for k in params:
        if k not in declared:
            raise EvoError(f"--{k.replace('_', '-')} is not a parameter of strategy {cls.name!r} "
                           f"(its parameters: {', '.join(sorted(declared)) or 'none'})")
    space = load_space(args.space, family) if args.space else None
    return RunSettings(name=args.name, space=space, strategy_params=tuple(params.items()), **given)


def _resumed_settings(args: argparse.Namespace) -> tuple[RunFolder, RunSettings]:
    folder = RunFolder(args.resume)
    settings = folder.settings()
    fixed = [k for k in RUN_FLAGS if k not in EXECUTION and getattr(args, k) is not None]
    fixed += [k for k in ("space", "name") if getattr(args, k) is not None]
    fixed += ["no_handset_seeds"] if args.no_handset_seeds else []
    fixed += list(_given_params(args))
    if fixed:
        opts = ", ".join("--" + k.replace("_", "-") for k in fixed)
        raise EvoError(f"{folder.path}: {opts} cannot change on --resume (fixed by {folder.file('settings.toml')})")
    changes = {k: getattr(args, k) for k in EXECUTION if getattr(args, k) is not None}
    return folder, replace(settings, **changes)


def run(args: argparse.Namespace) -> int:
    if args.resume and args.name:
        raise EvoError("give either --name (a new run) or --resume (an existing one), not both")
    if args.resume:
        rf, settings = _resumed_settings(args)
        rf.read_checkpoint()  # a missing or damaged checkpoint is refused before anything is touched
        folder = rf.path
    else:
        settings = _new_settings(args)
        folder = create_run(settings, args.runs_dir)
    try:
        outcome = run_search(folder, settings, progress=not args.quiet)
    except BaseException:
        if not args.resume:
            discard_unstarted(folder)
        raise
    if not args.quiet:
        print(f"{folder}: {outcome.generations} generations, {outcome.evaluations} evaluations, "
              f"best {settings.objective} {outcome.best:.6f} ({outcome.reason})")
        print(f"best config: {folder / 'best.toml'}; export with: evo export {folder} -o FILE.toml")
    return 0
