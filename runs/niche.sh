#!/usr/bin/env bash
# The committed climber runs again with evo evolve's defaults since the niche strategy
# became the default (issue 12: strategy niche, racing by successive halving over 6
# training scenarios of 30 s per regime, 60 generations, stagnation 15, seed 1, 2 workers):
# one run per regime and one across regimes, one after another. Appends the commands and
# wall times to runs/RUNS.md and exports each best config. runs/raced-* (the same defaults
# with the ga: runs/raced.sh) and the unraced runs stay as they were made.
set -u
cd "$(dirname "$0")/.."
. runs/record.sh
PY=${PYTHON:-python}
MD=runs/RUNS.md
{
  echo
  echo "## Niche runs: the default strategy since issue 12 (runs/niche.sh)"
  echo
  echo "Written by runs/niche.sh (started $(date -u +%Y-%m-%dT%H:%M:%SZ) on $(nproc) cores, git $(git rev-parse --short HEAD))."
  echo
  echo "| run | command | wall time (s) | exit | generations | evaluations | best positions_mae (m) |"
  echo "|---|---|---|---|---|---|---|"
} >> "$MD"
for regime in ${REGIMES:-all fast medium slow}; do
  record_run "niche-$regime" --quiet --regime "$regime"
done
echo >> "$MD"
echo "Finished $(date -u +%Y-%m-%dT%H:%M:%SZ)." >> "$MD"
