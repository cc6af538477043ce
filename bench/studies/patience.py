"""Does stopping on validation (``evo evolve --validation-patience K``) save evaluations at no
held-out cost? (issue 28 item 2; docs/search.md "Validation").

Per seed, the same run (the default strategy and racing, the climber, one regime) with
``--validation N --validation-every G`` and without and with ``--validation-patience K``; each
run's export (the validation pick) scored on ``heldout/<regime>`` with ``evo evaluate``.
Prints per seed the generations and evaluations each run took and the held-out end-point
MAE of what it exports, then the means and the paired Wilcoxon p of the held-out difference.

    python bench/studies/patience.py --seeds 1-6 --n-jobs 2
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from evo.cli import main as evo  # noqa: E402


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def one(seed: int, patience: int, args: argparse.Namespace, runs: Path) -> dict[str, float]:
    """One run and the held-out score of its export."""
    name = f"s{seed}-k{patience}"
    cmd = ["evolve", "--name", name, "--runs-dir", str(runs), "--regime", args.regime, "--estimator", "climber",
           "--generations", str(args.generations), "--scenarios-count", str(args.count), "--scenario-duration",
           str(args.duration), "--validation", str(args.validation), "--validation-every", str(args.every),
           "--seed", str(seed), "--n-jobs", str(args.n_jobs), "--stagnation", "0", "--quiet"]
    if patience:
        cmd += ["--validation-patience", str(patience)]
    if evo(cmd) != 0:
        raise SystemExit(f"evo {' '.join(cmd)} failed")
    run = runs / name
    with open(run / "history.csv", newline="") as fh:
        history = list(csv.DictReader(fh))
    with open(run / "evaluations.csv", newline="") as fh:
        evaluations = sum(1 for _ in fh) - 1
    config, out = runs / f"{name}.toml", runs / f"{name}.csv"
    if evo(["export", str(run), "-o", str(config)]) != 0 or evo(
            ["evaluate", "--config", str(config), "--no-baselines", "--scenarios", "heldout", "--regimes", args.regime,
             "-o", str(out)]) != 0:
        raise SystemExit(f"scoring {run} failed")
    with open(out, newline="") as fh:
        mae = next(float(r["mae"]) for r in csv.DictReader(fh) if r["quantity"] == "positions")
    return {"generations": len(history), "evaluations": evaluations, "heldout": mae}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1-6")
    ap.add_argument("--regime", default="medium")
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--count", type=int, default=3, help="training scenarios per regime (default 3)")
    ap.add_argument("--duration", type=float, default=15.0)
    ap.add_argument("--validation", type=int, default=3)
    ap.add_argument("--every", type=int, default=2, help="--validation-every (default 2)")
    ap.add_argument("--patience", type=int, default=3)
    ap.add_argument("--n-jobs", type=int, default=2)
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in _seeds(args.seeds):
            full, cut = one(seed, 0, args, Path(tmp)), one(seed, args.patience, args, Path(tmp))
            rows.append((seed, full, cut))
            print(f"seed {seed}: without patience {full['generations']} generations, {full['evaluations']} "
                  f"evaluations, held-out {full['heldout']:.4f}; with patience {args.patience} {cut['generations']}, "
                  f"{cut['evaluations']}, {cut['heldout']:.4f}", flush=True)
    a = np.array([r[1]["heldout"] for r in rows])
    b = np.array([r[2]["heldout"] for r in rows])
    ev = np.array([r[2]["evaluations"] / r[1]["evaluations"] for r in rows])
    from scipy.stats import wilcoxon

    p = float(wilcoxon(a, b).pvalue) if np.any(a != b) else 1.0
    print(f"\n{len(rows)} seeds, {args.regime}: held-out without patience {a.mean():.4f} (sd {a.std(ddof=1):.4f}), "
          f"with {b.mean():.4f} (sd {b.std(ddof=1):.4f}); with - without {np.mean(b - a):+.4f} ± "
          f"{np.std(b - a, ddof=1):.4f}, Wilcoxon p = {p:.2g}; evaluations with patience {ev.mean():.2f} of "
          f"those without (min {ev.min():.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
