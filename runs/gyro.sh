#!/usr/bin/env bash
# The gyro runs of issue 13: one climber run per regime on train-noisy+gyro (the held-out
# noise model, a MotionPlus on each unit with the held-out gyro noise, a 1-s calibration
# lead-in), the default gyro space (ClimberSpace(gyro=True)), 2 workers each, one after
# another. Appends the commands and wall times to runs/RUNS.md and exports each best config.
set -u
cd "$(dirname "$0")/.."
. runs/record.sh
PY=${PYTHON:-python}
MD=runs/RUNS.md
COMMON="--strategy ga --population 32 --seed 1 --n-jobs 2 --backend loky --objective positions_mae --scenarios train-noisy+gyro --scenarios-count 3 --scenario-duration 60 --stagnation 15 --generations 40 --time-budget 600 --quiet"
record_header "Gyro runs (issue 13)" runs/gyro.sh
for regime in ${REGIMES:-slow fast medium}; do
  record_run "gyro-$regime" $COMMON --regime "$regime"
done
echo >> "$MD"
echo "Finished $(date -u +%Y-%m-%dT%H:%M:%SZ)." >> "$MD"
