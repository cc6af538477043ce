"""``evo convert-run``: turn a run folder of an older evo (pickle checkpoint, run format 1)
into today's data-only format (docs/search.md "Converting older runs")."""

from __future__ import annotations

import argparse

from evo.search.convert import convert_run


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "convert-run", help="convert a run folder of an older evo (pickle checkpoint) to the data-only format",
        description="Rewrite settings.toml and replace checkpoint.pkl by checkpoint.json, so the run can be "
                    "resumed, exported and compared. Reading a pickle can run code: evo does it only with --trust, "
                    "and then accepts nothing but numpy arrays in it.",
        epilog="Example: evo convert-run runs/all --trust",
    )
    p.add_argument("run_folder", metavar="RUN", help="a run folder written by an older evo")
    p.add_argument("--trust", action="store_true",
                   help="I made this folder or trust its origin: read its pickle checkpoint (numpy arrays only)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    settings = convert_run(args.run_folder, trust=args.trust)
    print(f"converted {args.run_folder} (run '{settings.name}') to run format 2; resume it with "
          f"evo evolve --resume {args.run_folder}")
    return 0
