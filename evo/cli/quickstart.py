"""``evo quickstart``: the main job in miniature, on built-in defaults — a short evolution
across regimes, the tuned config exported, and the compare report (thesis: "Finding optimal
algorithm settings"; SPEC §6). It chains ``evo evolve``, ``evo export`` and ``evo compare``
with small sizes, so it finishes in about 47-95 s on 2 idle cores, by machine (the first run also
compiles: 88-113 s on the faster machine, by the hour, 185 s on the slower one before the split
compile).

The family it tunes is the one that wins on the held-out sets (issue 11: "the better family
by regime becomes what evo quickstart ... recommend[s]"): the Kalman filter with its
hypothesis bank (docs/model.md "Static twins and the hypothesis bank"), whose space file it
writes next to the run; ``--estimator climber`` tunes the thesis's hill climber instead.

Its evolution runs without the default validation set (``--validation 0``): at generations 5,
10 and 12 it would score each new hall-of-fame entry on 9 more scenarios (3 per regime), time
a 12-generation demo does not have; the exported config is the training best, which the
report then scores on held-out scenarios (docs/search.md "Validation").

Re-running replaces only a folder quickstart made (its marker file), and only once every step
has succeeded: the earlier folder waits beside it and is put back on any failure or Ctrl-C
(docs/reliability.md "The rules").
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

from evo.atomic import atomic_write_text
from evo.errors import EvoError

MARKER = ".evo-quickstart"
#: Measured wall seconds of the default quickstart on two idle cores (docs/benchmarks.md
#: "Quickstart"), as (fastest, slowest) of the machines it was timed on: its steps with the
#: compiled code cached, and what a first run adds to compile (2026-12-22: the kalman
#: quickstart 47-52 and 95 s cached, 88-113 and 185 s with numba's cache empty).
MEASURED_S = {"kalman": (47.0, 95.0), "climber": (26.0, 47.0)}
#: (The kalman compile: 41 s on C with the split compile of 311c330, 90 s on B before it.)
COMPILE_S = {"kalman": (41.0, 90.0), "climber": (35.0, 35.0)}
#: The defaults those were measured with: the expected time scales with their product.
DEFAULT_SIZE = 12 * 12 * 20.0
#: The search space of the default family: the kalman deviations on the hypothesis bank.
BANK_SPACE = 'family = "kalman"\nbank = true\n'


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "quickstart", help="a short evolution on the default scenarios, exporting a config and a report",
        description="Evolve estimator settings for a few generations on small training sets of the fast, medium "
                    "and slow regimes, export the best configuration, and compare it with the baselines and the "
                    "hand-set configurations on held-out scenarios. Everything goes to --out (default "
                    "out/quickstart): run/ (the run folder), tuned.toml (the exported config) and report/ "
                    "(report.md, compare.csv, figures). Re-running replaces that folder.",
        epilog="Example: evo quickstart --n-jobs 2   (then open out/quickstart/report/report.md)",
    )
    p.add_argument("--out", default="out/quickstart", metavar="DIR", help="output folder (default: out/quickstart)")
    p.add_argument("--n-jobs", type=int, default=2, help="worker processes (default: 2)")
    p.add_argument("--estimator", choices=("kalman", "climber"), default="kalman",
                   help="the family to tune (default: kalman, with its hypothesis bank: the better family on "
                        "every held-out regime, docs/model.md)")
    # 12: for the climber, the niche strategy's first 4 generations are its warm-up (2 per niche),
    # whose best was a hand-set seed; with 12 it beat static_smooth on heldout fast, medium and
    # slow (26-47 s in all). The kalman bank's run beats it raw on every held-out set (52-95 s with
    # the compiled code cached, 114-185 s in a fresh clone, whose first run compiles), but its best is
    # the space's seed: 12 generations on these small sets found nothing better (docs/model.md).
    p.add_argument("--generations", type=int, default=12, help="generations to evolve (default: 12)")
    p.add_argument("--population", type=int, default=12, help="individuals per generation (default: 12)")
    p.add_argument("--duration", type=float, default=20.0, metavar="S", help="seconds per scenario (default: 20)")
    p.add_argument("--seed", type=int, default=0, help="the search's seed (default: 0)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    # Every flag is checked before anything is deleted: the run's settings and strategy are
    # built now exactly as the evolve step will build them.
    from evo.search.settings import RunSettings, make_strategy

    make_strategy(RunSettings(name="run", regime="all", generations=args.generations, scenarios_count=1,
                              scenario_duration=args.duration, n_jobs=args.n_jobs, seed=args.seed,
                              strategy_params=(("population", args.population),)))
    if out.is_symlink():
        raise EvoError(f"{out}: is a symbolic link; give a plain folder as --out")
    if out.exists() and not out.is_dir():
        raise EvoError(f"{out}: is a file, not a folder; give another --out")
    if out.exists() and not (out / MARKER).exists():
        raise EvoError(f"{out}: exists and was not made by evo quickstart; give another --out")
    # The old folder is moved aside, not deleted, until every step has succeeded: a late
    # failure (or Ctrl-C) puts it back as it was (a refused command changes nothing).
    old = _move_aside(out)
    try:
        code = _steps(args, out)
    except BaseException:
        _restore(out, old)
        raise
    if code:
        _restore(out, old)
        return code
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return 0


def _move_aside(out: Path) -> Path | None:
    """Rename an earlier quickstart folder to a hidden sibling; None when there is none."""
    if not out.exists():
        return None
    aside = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    os.replace(out, aside / out.name)
    return aside / out.name


def _restore(out: Path, old: Path | None) -> None:
    """Remove what a failed quickstart made in ``out`` and put the earlier folder back."""
    if out.exists() and (out / MARKER).exists():
        shutil.rmtree(out, ignore_errors=True)
    if old is not None:
        os.replace(old, out)
        old.parent.rmdir()


def expected_seconds(args: argparse.Namespace) -> tuple[float, float]:
    """Roughly how long the steps take on two idle cores with the code compiled, (fastest,
    slowest machine): the measured default scaled by generations × population × seconds per
    scenario, and by 2 / n_jobs."""
    size = args.generations * args.population * args.duration / DEFAULT_SIZE
    scale = size * 2.0 / max(1, min(args.n_jobs, 2))
    lo, hi = MEASURED_S[args.estimator]
    return lo * scale, hi * scale


def _span(lo: float, hi: float) -> str:
    return f"{lo:.0f}" if round(lo) == round(hi) else f"{lo:.0f}–{hi:.0f}"


def plan(args: argparse.Namespace, out: Path) -> str:
    """What the quickstart is about to do, and how long it should take (said before it starts)."""
    family = ("the Kalman filter with its hypothesis bank" if args.estimator == "kalman"
              else "the thesis's hill climber")
    est, compile_s = _span(*expected_seconds(args)), _span(*COMPILE_S[args.estimator])
    return (f"evo quickstart: evolving {family} for {args.generations} generations of {args.population} "
            f"candidates on one {args.duration:g}-s scenario of each regime ({args.n_jobs} worker process"
            f"{'es' if args.n_jobs != 1 else ''}), then exporting the best to {out / 'tuned.toml'} and comparing it "
            f"with the baselines and the thesis's hand-set configs on held-out scenarios ({out / 'report'}).\n"
            f"Expected: about {est} s on two idle cores (by machine), {compile_s} s more on the first run (it "
            f"compiles the estimator); longer on a busy machine. Each generation prints a line (a bar on a terminal).")


def _compile_part(part: str) -> None:
    """Compile one of the estimator's kernels (or load it from numba's cache): ``"bank"`` the
    Kalman bank's loop on a 3-s stream (started in the calibration pose, so that the climber
    is not needed), ``"climber"`` the climber's, which the bank's start runs, and ``"tail"``
    kernels the bank's own compile reaches late (:func:`~evo.estimator.kalman.bank.compile_tail`),
    with the types the bank calls them with."""
    from dataclasses import replace

    from evo import api
    from evo.estimator.kalman.space import KalmanSpace

    if part == "tail":
        from evo.estimator.kalman.bank import compile_tail

        compile_tail()
        return
    config = replace(KalmanSpace(bank=True).base, start="calibration") if part == "bank" else \
        api.load_config("climber")
    api.estimate(config, api.simulate("slow", duration=3.0, seed=0))  # past the calibration pose


#: Which worker compiles what. The bank's loop takes 45 s alone and the climber's 23 s (machine
#: C, idle); the bank's tail in the second worker first (19 s) is in numba's cache before the
#: bank's compile reaches it, which then takes 33 s: the step went from 47-48 s to 42-43 s
#: (docs/benchmarks.md "Quickstart").
COMPILE_PLAN = (("bank",), ("tail", "climber"))


def _compile_parts(parts: tuple[str, ...]) -> None:
    for part in parts:
        _compile_part(part)


def compile_estimators(n_jobs: int) -> None:
    """Compile the kernels the Kalman bank's evolution runs, split over the workers
    (:data:`COMPILE_PLAN`; one worker compiles all in turn): a first run compiles them in
    about 60 % of the time one worker would take (42 s against 68 s on machine C; the workers
    are joblib's reusable loky ones, which the evolution then uses)."""
    from joblib import Parallel, delayed

    jobs = max(1, min(n_jobs, 2))
    # one worker: the tail would only be compiled twice over (19 s to save 12)
    plan = COMPILE_PLAN if jobs == 2 else (("bank", "climber"),)
    Parallel(n_jobs=jobs, backend="loky")(delayed(_compile_parts)(parts) for parts in plan)


def _steps(args: argparse.Namespace, out: Path) -> int:
    """Make ``out`` afresh and run evolve, export and compare into it; the first failing step's exit code."""
    from evo.cli import main as evo_main

    out.mkdir(parents=True)
    atomic_write_text(out / MARKER, "made by evo quickstart; re-running replaces this folder\n")
    print(plan(args, out), flush=True)
    t0 = time.perf_counter()
    family = ["--estimator", args.estimator]
    if args.estimator == "kalman":
        atomic_write_text(out / "space.toml", BANK_SPACE)
        family += ["--space", str(out / "space.toml")]
    steps = [
        ["evolve", "--regime", "all", "--name", "run", "--runs-dir", str(out), "--generations", str(args.generations),
         "--population", str(args.population), "--scenarios-count", "1", "--scenario-duration", str(args.duration),
         "--n-jobs", str(args.n_jobs), "--seed", str(args.seed), "--validation", "0", *family],
        ["export", str(out / "run"), "-o", str(out / "tuned.toml")],
        ["compare", str(out / "run"), "--count", "1", "--duration", str(args.duration), "--n-jobs", str(args.n_jobs),
         "-o", str(out / "report")],
    ]
    if args.estimator == "kalman":
        t_step = time.perf_counter()
        compile_estimators(args.n_jobs)
        print(f"(compiling the estimator, or loading it from the cache: {time.perf_counter() - t_step:.0f} s)",
              flush=True)
    for argv in steps:
        print(f"\n$ evo {' '.join(argv)}", flush=True)
        t_step = time.perf_counter()
        code = evo_main(argv)
        if code:
            return code
        print(f"({argv[0]}: {time.perf_counter() - t_step:.0f} s)", flush=True)
    print(f"\nquickstart done in {time.perf_counter() - t0:.0f} s: config {out / 'tuned.toml'}, "
          f"report {out / 'report' / 'report.md'}")
    return 0
