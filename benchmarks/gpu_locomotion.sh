#!/bin/bash
# Locomotion-stage GPU run: trains (or resumes) the gpu preset of each robot named in ROBOTS for
# at most MAX_MIN minutes in all, so the command ends inside the device's 10-minute limit; the run
# directories live under RUNS (carry it to the next command to resume). Usage on the device
# machine, after the wheel install line:
#   ROBOTS="go2 b2" MAX_MIN=8 PER_ROBOT_MIN=3.5 CARRIED=$PWD/runs/gpu bash benchmarks/gpu_locomotion.sh
# (CARRIED: a folder of loco-ROBOT.tgz from an earlier command's $OUT, to resume those runs)
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
RUNS=${RUNS:-/tmp/runs}
MAX_MIN=${MAX_MIN:-8}
t0=$(date +%s)
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt"
mkdir -p "$RUNS"
for robot in $ROBOTS; do  # a run carried in from an earlier command resumes
  if [ -f "${CARRIED:-/nonexistent}/loco-$robot.tgz" ]; then tar xzf "$CARRIED/loco-$robot.tgz" -C "$RUNS"; fi
done
for robot in $ROBOTS; do
  left=$(python3 -c "print(round(min(${PER_ROBOT_MIN:-99}, $MAX_MIN - ($(date +%s) - $t0) / 60 - 0.7), 2))")
  echo "$robot: $left minutes left" | tee -a "$OUT/train_locomotion.log"
  lovon train locomotion --preset gpu --robot "$robot" --out "$RUNS/loco-$robot" \
    --max-minutes "$left" ${EXTRA_SET:-} 2>&1 | tee -a "$OUT/train_locomotion.log" || true
done
for robot in $ROBOTS; do  # one file per run: $OUT keeps only files two folders down
  tar czf "$OUT/loco-$robot.tgz" --exclude=tb -C "$RUNS" "loco-$robot" || true
done
