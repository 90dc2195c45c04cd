#!/bin/bash
# A locomotion policy from scratch in two phases inside one device command: PHASE1_MIN minutes
# of the gpu preset with SET1, then PHASE2_MIN minutes from phase 1's last checkpoint
# (`init_from`) with SET2 (a dearer fall, a lower rate and entropy). Both runs are tarred into
# $OUT. Usage on the device machine, after the wheel install line:
#   ROBOT=go2 PHASE1_MIN=5.6 PHASE2_MIN=3.1 SET1="--set env.rewards.termination=-10" \
#     SET2="--set env.rewards.termination=-100" bash benchmarks/gpu_locomotion_two_phase.sh
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
RUNS=${RUNS:-/tmp/runs}
mkdir -p "$RUNS"
(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt") || true
t0=$(date +%s)
lovon train locomotion --preset "${PRESET:-gpu}" --robot "$ROBOT" --out "$RUNS/$ROBOT-phase1" \
  --max-minutes "$PHASE1_MIN" ${SET1:-} 2>&1 | tee "$OUT/train_${ROBOT}_phase1.log"
t1=$(date +%s)
lovon train locomotion --preset "${PRESET:-gpu}" --robot "$ROBOT" --out "$RUNS/$ROBOT-phase2" \
  --max-minutes "$PHASE2_MIN" --set init_from="$RUNS/$ROBOT-phase1" ${SET2:-} 2>&1 \
  | tee "$OUT/train_${ROBOT}_phase2.log"
t2=$(date +%s)
echo "phase 1: $((t1 - t0)) s, phase 2: $((t2 - t1)) s, both commands: $((t2 - t0)) s" | tee "$OUT/two_phase_time.txt"
for phase in phase1 phase2; do  # one file per run: $OUT keeps only files two folders down
  tar czf "$OUT/$ROBOT-$phase.tgz" --exclude=tb -C "$RUNS" "$ROBOT-$phase"
done
