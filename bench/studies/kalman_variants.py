"""What each structural choice of the kalman filter does, at a tuned config's deviations:
start (static / middle), clamping, saturation handling, iterations, and (with its own
deviations file) the state without accelerations. The measurement behind docs/model.md
"Kalman family".

    python bench/studies/kalman_variants.py runs/kalman/fast.toml --regime fast [--rates runs/kalman/first/fast-rates.toml]
    python bench/studies/kalman_variants.py runs/kalman/first/slow.toml --regime slow --noise-sources runs/medium/best_export.toml

Scored on training seeds the tuning never saw (train scenarios 3..5 of 30 s) and on the
held-out set. Each line: variant, raw and aligned end-point MAE, heading error, repairs.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from kalman_eval import kalman, scenarios_of, score  # noqa: E402

from evo.estimator.kalman import load_kalman_config  # noqa: E402
from evo.fitness.scenarios import scenario_set  # noqa: E402


def noise_sources(base, regime: str, climber_path: str) -> None:
    from evo.fitness.scenario import NoiseSpec
    from evo.fitness.scenarios import HELDOUT_NOISE
    from kalman_eval import climber

    specs = scenario_set("train", regime, count=6, duration=30)[3:]
    h = HELDOUT_NOISE
    sources = {"exact readings": NoiseSpec(quantise=False), "8-bit counts only": NoiseSpec(),
               "train noise (idle 0.7)": NoiseSpec(idle_noise=0.7), f"idle {h.idle_noise:g}": NoiseSpec(idle_noise=h.idle_noise),
               f"zero offset {h.zero_offset:g}": NoiseSpec(zero_offset=h.zero_offset),
               f"mount shift {h.mount_shift:g}": NoiseSpec(mount_shift=h.mount_shift),
               f"mount tilt {h.mount_tilt:g}": NoiseSpec(mount_tilt=h.mount_tilt), "all held-out noise": h}
    for label, noise in sources.items():
        scs = [replace(s, noise=noise).simulate() for s in specs]
        k, c = score(kalman(base), scs), score(climber(climber_path), scs)
        print(f"train/{regime} seeds 3-5, {label:24s} kalman raw {k['raw']:.4f} aligned {k['aligned']:.4f} | "
              f"climber raw {c['raw']:.4f} aligned {c['aligned']:.4f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--regime", required=True)
    ap.add_argument("--rates", help="a tuned config with state = rates")
    ap.add_argument("--sets", default="train,heldout")
    ap.add_argument("--noise-sources", metavar="CLIMBER_TOML",
                    help="instead: the config and this climber config on the unseen train seeds with each "
                         "held-out noise source alone (which one costs the filter what)")
    args = ap.parse_args()
    base = load_kalman_config(args.config)
    if args.noise_sources:
        noise_sources(base, args.regime, args.noise_sources)
        return
    variants = {
        "tuned": base,
        "start middle": replace(base, start="middle"),
        "no clamp": replace(base, clamp=False),
        "saturation drop": replace(base, saturation="drop"),
        "saturation keep": replace(base, saturation="keep"),
        "iterations 1 (EKF)": replace(base, iterations=1),
        "iterations 2": replace(base, iterations=2),
        "iterations 3": replace(base, iterations=3),
        "static candidates": replace(base, candidates=True),
        "reading-bias states": replace(base, bias=True),
    }
    if args.rates:
        variants["state rates (own tuning)"] = load_kalman_config(args.rates)
    for name in args.sets.split(","):
        if name == "train":
            scs = [s.simulate() for s in scenario_set("train", args.regime, count=6, duration=30)[3:]]
        else:
            scs = scenarios_of(f"{name}/{args.regime}")
        for label, cfg in variants.items():
            r = score(kalman(cfg), scs)
            print(f"{name}/{args.regime:7s} {label:26s} raw {r['raw']:.4f}  aligned {r['aligned']:.4f}  "
                  f"heading {r['heading']:5.1f} deg  repairs {r['repairs']}", flush=True)


if __name__ == "__main__":
    main()
