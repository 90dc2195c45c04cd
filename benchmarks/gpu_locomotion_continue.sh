#!/bin/bash
# Continues each robot's shipped locomotion run (a checkpoint under INIT/ROBOT, carried to the
# device) with stronger pushes and a dearer fall, for MIN minutes each; the runs are tarred
# into $OUT. Usage on the device machine, after the wheel install line:
#   ROBOTS="go2 b2" MIN=3.6 INIT=$PWD/runs/init EXTRA_SET="--set env.push_max_speed=1.0" \
#     bash benchmarks/gpu_locomotion_continue.sh
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
RUNS=${RUNS:-/tmp/runs}
mkdir -p "$RUNS"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt"
for robot in $ROBOTS; do
  lovon train locomotion --preset gpu --robot "$robot" --out "$RUNS/loco-$robot" \
    --max-minutes "$MIN" --set init_from="$INIT/$robot" ${EXTRA_SET:-} 2>&1 \
    | tee -a "$OUT/train_$robot.log" || true
  tar czf "$OUT/loco-$robot.tgz" --exclude=tb -C "$RUNS" "loco-$robot" || true
done
