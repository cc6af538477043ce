"""The long fuzz run of every reader (docs/reliability.md "Fuzzing"; tests/fuzzing.py):
``python bench/fuzz.py --count 100000`` sends that many mutated files, spread over the
readers, through them and prints per reader how many were refused with one line, how many
were accepted, and every failure (a traceback, a message that is not one line naming the
file, a changed input). Exit code 1 if there is any failure."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from fuzzing import Tally, fuzz, readers  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--count", type=int, default=12_000, help="mutated files in all (default: 12000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--only", default=None, help="comma-separated reader names")
    args = p.parse_args()
    rs = [r for r in readers() if args.only is None or r.name in args.only.split(",")]
    per = max(1, -(-args.count // len(rs)))  # at least --count in all
    total, failures = 0, 0
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, r in enumerate(rs):
            tally = Tally()
            t1 = time.perf_counter()
            fuzz(r, Path(tmp), per, args.seed * 1000 + i, tally)
            total += tally.files
            failures += len(tally.failures)
            print(f"{r.name:16s} {tally.files:7d} files: {tally.refused:7d} refused, {tally.accepted:7d} accepted, "
                  f"{len(tally.failures)} failures ({time.perf_counter() - t1:.1f} s)", flush=True)
            for f in tally.failures[:5]:
                print("   ", f.replace("\n", "\n    "))
    print(f"{total} mutated files through {len(rs)} readers in {time.perf_counter() - t0:.0f} s: {failures} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
