#!/usr/bin/env bash
# The committed climber runs again with evo evolve's defaults of issue 12's racing (racing by
# successive halving over 6 training scenarios of 30 s per regime; the ga, population 32, 60
# generations, stagnation 15, seed 1, 2 workers): one run per regime and one across regimes,
# one after another. Appends the commands and wall times to runs/RUNS.md and exports each
# best config. The unraced runs/fast, medium, slow and all stay as they were made. The ga was
# the default then; since the niche default (runs/niche.sh) it is named here.
exec "$(dirname "$0")/rerun.sh" raced "Raced runs: the defaults since issue 12 (runs/raced.sh)" --strategy ga
