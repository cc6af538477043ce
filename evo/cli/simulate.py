"""``evo simulate``: a scenario spec from flags, written as frames (SPEC §3–4)."""

from __future__ import annotations

import argparse

from evo.cli.common import add_geometry_args, add_scenario_args, check_output, spec_from_args
from evo.fitness.frames import write_frames
from evo.fitness.scenario import simulate


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="simulate a scenario and write its frames",
        description="Simulate arm motion (Hermite movements between random poses) with exact accelerations "
                    "and WiiMote 8-bit readings, and write one row per frame: t, true angles a1..a7 with "
                    "their derivatives da*/dda*, exact readings r<sensor><axis> (m/s²), counts c*, and "
                    "the readings the estimator sees, o*.",
        epilog="Example: evo simulate --regime slow --seed 3 --duration 30 -o slow.parquet",
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="frames file to write (.parquet or .csv)")
    add_scenario_args(p)
    add_geometry_args(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out = check_output(args.output, (".parquet", ".csv"))
    spec = spec_from_args(args)
    scenario = simulate(spec)
    write_frames(scenario.frames, out)
    print(f"wrote {len(scenario)} frames ({spec.duration:g} s, {spec.group}) to {out}")
    return 0
