"""Benchmark (issue 12, item 4): the all-regime run with and without racing, side by side, one
right after the other on the same machine, each best config then scored on the held-out set.

    python bench/studies/racing_runs.py --out runs/racing-bench            # the variants below, in order
    python bench/studies/racing_runs.py --out runs/racing-bench --report-only

Each variant is one ``evo evolve --regime all --name VARIANT --runs-dir OUT --quiet ...`` (its
flags are printed and stored), timed as a whole process (wall seconds, workers' start and
the scenarios' simulation included). Per variant it reports: wall time and its ratio to the
first variant's, generations, evaluations, the frames actually scored against an unraced
run of the same evaluations (from evaluations.csv's ``rungs``), the training best, and the
best config's positions MAE on the ``heldout`` set of regime ``all`` (9 scenarios of 60 s,
all frames pooled: the figure ``evo evaluate --scenarios heldout`` and ``evo compare`` print
for heldout/all). A variant
already in ``OUT/summary.csv`` is not run again (an interrupted benchmark resumes).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from evo.atomic import atomic_write_text
from evo.estimator.registry import load_config
from evo.fitness.fitness import Fitness
from evo.fitness.scenarios import scenario_set
from evo.search.folder import RunFolder
from evo.search.racing import rungs
from evo.search.settings import training_specs

VARIANTS: dict[str, list[str]] = {
    "unraced": [],
    "halving": ["--racing", "halving"],
    "halving-6x30": ["--racing", "halving", "--scenarios-count", "6", "--scenario-duration", "30"],
}


def heldout_score(config_path: Path) -> float:
    return Fitness(scenario_set("heldout", "all"), aggregate="pooled")(load_config(config_path))


def frames_scored(folder: Path) -> tuple[int, int]:
    """(frames scored, frames an unraced run of the same evaluations would score)."""
    settings = RunFolder(folder).settings()
    specs = training_specs(settings)
    frames = [len(s.simulate()) for s in specs]
    per_rung = [sum(frames[k] for k in step) for step in rungs([s.group for s in specs])]
    ev = pd.read_csv(folder / "evaluations.csv")
    full = sum(frames) * len(ev)
    if "rungs" not in ev:
        return full, full
    cum = pd.Series(per_rung).cumsum()
    return int(sum(cum[int(r) - 1] for r in ev["rungs"])), full


def measure(name: str, flags: list[str], out: Path, n_jobs: int) -> dict:
    # The ga: the default strategy when this was measured (runs/racing-bench); niche is now.
    cmd = [sys.executable, "-m", "evo.cli", "evolve", "--regime", "all", "--name", name, "--runs-dir", str(out),
           "--quiet", "--n-jobs", str(n_jobs), "--strategy", "ga", *flags]
    print("$", " ".join(cmd[2:]), flush=True)
    t0 = time.monotonic()
    subprocess.run(cmd, check=True)
    wall = time.monotonic() - t0
    return {"variant": name, "flags": " ".join(flags), "wall_s": round(wall, 1), **summarise(out / name)}


def summarise(folder: Path) -> dict:
    hist = pd.read_csv(folder / "history.csv")
    scored, full = frames_scored(folder)
    return {"generations": int(hist.generation.iloc[-1]), "evaluations": int(hist.evaluations.iloc[-1]),
            "frames_scored": scored / full, "train_best": float(hist.best_so_far.iloc[-1]),
            "heldout_all": heldout_score(folder / "best.toml")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated, from: " + ", ".join(VARIANTS))
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    summary = out / "summary.csv"
    rows = pd.read_csv(summary).to_dict("records") if summary.exists() else []
    done = {r["variant"] for r in rows}
    for name in args.variants.split(","):
        if name in done or args.report_only:
            continue
        rows.append(measure(name, VARIANTS[name], out, args.n_jobs))
        atomic_write_text(summary, pd.DataFrame(rows).to_csv(index=False))
    if not rows:
        return 0
    df = pd.DataFrame(rows)
    df["speedup"] = df.wall_s.iloc[0] / df.wall_s
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(df.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
