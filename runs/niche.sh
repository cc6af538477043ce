#!/usr/bin/env bash
# The committed climber runs again with evo evolve's defaults since the niche strategy
# became the default (issue 12: strategy niche, racing by successive halving over 6
# training scenarios of 30 s per regime, 60 generations, stagnation 15, seed 1, 2 workers):
# one run per regime and one across regimes, one after another. Appends the commands and
# wall times to runs/RUNS.md and exports each best config. runs/raced-* (the same defaults
# with the ga: runs/raced.sh) and the unraced runs stay as they were made.
exec env REGIMES="${REGIMES:-all fast medium slow}" "$(dirname "$0")/rerun.sh" niche "Niche runs: the default strategy since issue 12 (runs/niche.sh)"
