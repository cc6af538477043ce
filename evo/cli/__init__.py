"""The ``evo`` command line. Each subcommand lives in its own module of this package and
registers itself through ``register(subparsers)``; errors meant for users
(:class:`evo.errors.EvoError`) end the command with one line and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from evo import __version__
from evo.errors import EvoError

#: Subcommand modules, in the order ``evo --help`` lists them.
COMMANDS: tuple[str, ...] = ("simulate", "estimate", "evaluate", "evolve", "compare", "export", "quickstart",
                            "record", "replay", "live", "align")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="evo",
        description="Tune an accelerometer arm-pose estimator by evolution: simulate scenarios, "
                    "run the estimator, score configurations.",
        epilog="Run 'evo COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"evo {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"evo.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except EvoError as exc:
        print(f"evo {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"evo {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
