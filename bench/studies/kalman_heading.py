"""Heading error of a kalman config over time: the heading-aligned turn's mean absolute
value (deg) in consecutive windows of each stream, pooled over a scenario set (issue 13:
"heading error bounded over 60 s"; docs/model.md "Kalman with gyros").

    python bench/studies/kalman_heading.py runs/kalman-gyro/kalman-gyro.toml [--sets heldout+gyro/slow,heldout+gyro/fast] [--window 10]

Nothing here is asserted: read the numbers.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from kalman_eval import scenarios_of  # noqa: E402

from evo.estimator.kalman import KalmanEstimator, load_kalman_config  # noqa: E402
from evo.fitness.aligned import aligned_error_sums  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--sets", default="heldout+gyro/slow,heldout+gyro/fast")
    ap.add_argument("--window", type=float, default=10.0, help="window seconds (default 10)")
    args = ap.parse_args()
    cfg = load_kalman_config(args.config)
    for where in args.sets.split(","):
        scs = scenarios_of(where)
        rows: dict[int, list[float]] = {}
        for sc in scs:
            f = sc.frames
            est = KalmanEstimator(cfg, sc.geometry).run(f.t, f.observed, f.gyro)
            w = ((f.t - f.t[0]) // args.window).astype(int)
            for k in np.unique(w):
                sel = w == k
                rows.setdefault(int(k), []).append(
                    aligned_error_sums(f.angles[sel], est[sel], sc.geometry).value("heading", "mae"))
        cells = "  ".join(f"{k * args.window:g}-{(k + 1) * args.window:g} s: {np.mean(v):5.1f}" for k, v in sorted(rows.items()))
        print(f"{where:20s} heading mae (deg) by window, mean over {len(scs)} streams:  {cells}")


if __name__ == "__main__":
    main()
