#!/usr/bin/env bash
# The committed climber runs again with evo evolve's defaults of issue 12's racing (racing by
# successive halving over 6 training scenarios of 30 s per regime; the ga, population 32, 60
# generations, stagnation 15, seed 1, 2 workers): one run per regime and one across regimes,
# one after another. Appends the commands and wall times to runs/RUNS.md and exports each
# best config. The unraced runs/fast, medium, slow and all stay as they were made. The ga was
# the default then; since the niche default (runs/niche.sh) it is named here.
set -u
cd "$(dirname "$0")/.."
. runs/record.sh
PY=${PYTHON:-python}
MD=runs/RUNS.md
{
  echo
  echo "## Raced runs: the defaults since issue 12 (runs/raced.sh)"
  echo
  echo "Written by runs/raced.sh (started $(date -u +%Y-%m-%dT%H:%M:%SZ) on $(nproc) cores, git $(git rev-parse --short HEAD))."
  echo
  echo "| run | command | wall time (s) | exit | generations | evaluations | best positions_mae (m) |"
  echo "|---|---|---|---|---|---|---|"
} >> "$MD"
for regime in ${REGIMES:-fast medium slow all}; do
  record_run "raced-$regime" --quiet --regime "$regime" --strategy ga
done
echo >> "$MD"
echo "Finished $(date -u +%Y-%m-%dT%H:%M:%SZ)." >> "$MD"
