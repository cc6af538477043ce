#!/usr/bin/env bash
# One climber run per regime (REGIMES, default "fast medium slow all") with evo evolve's
# defaults plus FLAGS, one after another, as runs/PREFIX-REGIME; appends a section TITLE with
# the commands and wall times to runs/RUNS.md and exports each best config.
#   runs/rerun.sh PREFIX TITLE [FLAGS...]        (runs/raced.sh and runs/niche.sh call it)
set -u
cd "$(dirname "$0")/.."
. runs/record.sh
PY=${PYTHON:-python}
MD=runs/RUNS.md
prefix=$1 title=$2
shift 2
record_header "$title" "runs/$prefix.sh"
for regime in ${REGIMES:-fast medium slow all}; do
  record_run "$prefix-$regime" --quiet --regime "$regime" "$@"
done
echo >> "$MD"
echo "Finished $(date -u +%Y-%m-%dT%H:%M:%SZ)." >> "$MD"
