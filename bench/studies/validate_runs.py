"""What the default validation (issue 28 item 2; docs/search.md "Validation") would have made
the committed runs export: each run's final hall of fame scored on the validation set a run
with ``--validation N`` scores it on, its pick, and rank 1 and the pick scored on the held-out
sets of the run's regimes and on the motion-capture clips.

Validation changes nothing in the search (tests/test_validation.py), and a run's last
validation point is its last generation, so this is exactly what re-running the committed run
with validation on and exporting it gives, without the hours of search. Prints one row per
run and set: the run's objective and the raw end-point MAE of rank 1 and of the pick.

    python bench/studies/validate_runs.py runs/all runs/kalman-bank-all --n-jobs 2
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from evo.fitness.fitness import Objective  # noqa: E402
from evo.fitness.scenarios import scenario_set  # noqa: E402
from evo.search.folder import RunFolder  # noqa: E402
from evo.search.parallel import Evaluator  # noqa: E402
from evo.search.settings import DEFAULT_VALIDATION  # noqa: E402
from evo.search.validation import validation_specs  # noqa: E402
from evo.search.verify import verified_hall  # noqa: E402


def study(folder: Path, n: int, count: int, duration: float, n_jobs: int) -> list[tuple]:
    rf = RunFolder(folder)
    settings, rows = verified_hall(rf)
    decode = settings.space.decode
    configs = [decode(np.array(r["genome"])) for r in rows]
    val = validation_specs(replace(settings, validation=n))
    sets = {f"heldout/{r}": scenario_set("heldout" + ("+gyro" if "+gyro" in settings.scenario_set else ""), r,
                                         count=count, duration=duration) for r in settings.regimes}
    sets["mocap"] = scenario_set("mocap")
    out = []
    with Evaluator(val, settings.objective, settings.aggregate, n_jobs=n_jobs) as ev:
        scores = [r.score for r in ev.evaluate(configs)]
        pick = min(range(len(rows)), key=lambda i: (scores[i], i))
        out.append((folder.name, "validation", settings.objective, scores[0], scores[pick], pick + 1, len(rows)))
        for name, specs in sets.items():
            for objective in dict.fromkeys([settings.objective, "positions_mae"]):
                obj = Objective.parse(objective)
                a, b = (r.score for r in ev.evaluate_on([configs[0], configs[pick]], specs, obj))
                out.append((folder.name, name, objective, a, b, pick + 1, len(rows)))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--validation", type=int, default=DEFAULT_VALIDATION, help="validation scenarios per regime")
    ap.add_argument("--heldout-count", type=int, default=3, help="held-out scenarios per arm variant (default 3)")
    ap.add_argument("--heldout-duration", type=float, default=60.0)
    ap.add_argument("--n-jobs", type=int, default=2)
    args = ap.parse_args()
    print("| run | set | objective | rank 1 | validation pick | pick's rank |")
    print("|---|---|---|---|---|---|")
    for folder in args.runs:
        for run, name, objective, a, b, rank, size in study(folder, args.validation, args.heldout_count,
                                                            args.heldout_duration, args.n_jobs):
            print(f"| {run} | {name} | {objective} | {a:.4f} | {b:.4f} | {rank} of {size} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
