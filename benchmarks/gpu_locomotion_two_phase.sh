#!/bin/bash
# A locomotion policy from scratch in two phases inside one device command: PHASE1_MIN minutes
# of the gpu preset with SET1, then PHASE2_MIN minutes from phase 1's last checkpoint
# (`init_from`) with SET2 (a dearer fall, a lower rate and entropy). Both runs are tarred into
# $OUT. Usage on the device machine, after the wheel install line:
#   ROBOT=go2 PHASE1_MIN=5.6 PHASE2_MIN=3.1 SET1="--set env.rewards.termination=-10" \
#     SET2="--set env.rewards.termination=-100" bash benchmarks/gpu_locomotion_two_phase.sh
# INIT=DIR (a run, or a policy directory such as robots/go2/policy; add --set critic_warmup=…
# to SET2 for the latter) skips phase 1 and starts phase 2 from DIR. From scratch, `refine.*`
# does both phases in one run and one compile instead (docs/locomotion.md; the Go2's gpu preset).
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
RUNS=${RUNS:-/tmp/runs}
mkdir -p "$RUNS"
(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt") || true
t0=$(date +%s)
PHASES="phase2"
if [ -z "${INIT:-}" ]; then
  lovon train locomotion --preset "${PRESET:-gpu}" --robot "$ROBOT" --out "$RUNS/$ROBOT-phase1" \
    --max-minutes "$PHASE1_MIN" ${SET1:-} 2>&1 | tee "$OUT/train_${ROBOT}_phase1.log"
  INIT="$RUNS/$ROBOT-phase1"
  PHASES="phase1 phase2"
fi
t1=$(date +%s)
lovon train locomotion --preset "${PRESET:-gpu}" --robot "$ROBOT" --out "$RUNS/$ROBOT-phase2" \
  --max-minutes "$PHASE2_MIN" --set init_from="$INIT" ${SET2:-} 2>&1 \
  | tee "$OUT/train_${ROBOT}_phase2.log"
t2=$(date +%s)
echo "phase 1: $((t1 - t0)) s, phase 2: $((t2 - t1)) s, both commands: $((t2 - t0)) s" | tee "$OUT/two_phase_time.txt"
for phase in $PHASES; do  # one file per run: $OUT keeps only files two folders down
  tar czf "$OUT/$ROBOT-$phase.tgz" --exclude=tb -C "$RUNS" "$ROBOT-$phase"
done
