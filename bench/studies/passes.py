"""How many passes per step size the climber needs: score and speed of the thesis's
initial configuration for 1, 2, 4 and 100 passes per level on the train sets (the
measurement behind the default ``passes = 1``, docs/model.md).

    python bench/studies/passes.py [--regimes slow,fast] [--passes 1,2,4,100]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from evo.estimator import ClimberEstimatorConfig
from evo.fitness import Fitness, scenario_set


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regimes", default="slow,fast")
    ap.add_argument("--passes", default="1,2,4,100")
    args = ap.parse_args()
    base = ClimberEstimatorConfig()
    print("| regime | passes | positions_mae (m) | frames/s |")
    print("|---|---|---|---|")
    for regime in args.regimes.split(","):
        fitness = Fitness(scenario_set("train", regime))
        fitness.evaluate(replace(base, climber=replace(base.climber, halvings=1)))  # simulate, compile
        for passes in (int(p) for p in args.passes.split(",")):
            config = replace(base, climber=replace(base.climber, passes=passes))
            t0 = time.perf_counter()
            result = fitness.evaluate(config)
            rate = fitness.frames / (time.perf_counter() - t0)
            print(f"| {regime} | {passes} | {result.score:.3f} | {rate:,.0f} |")


if __name__ == "__main__":
    main()
