#!/bin/bash
# The Go2 from scratch in one command and one compiled program: the 2026-12-14 one-command
# recipe, its last 22 % refined (a dear fall, both tracking terms at 1.5, 30 % turns on the
# spot and 30 % fast walks, lr 1e-4, entropy 0.003). Run on the device machine after the
# wheel install line; results under $OUT.
set -euo pipefail
OUT=${OUT:-/tmp/out}
(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt") || true
t0=$(date +%s)
lovon train locomotion --preset gpu --robot go2 --out /tmp/runs/go2 --max-minutes "${MAX_MIN:-9.2}" \
  --set env.push_max_speed=0.75 --set env.rewards.termination=-10 --set env.rewards.tracking_lin_vel=1.5 \
  --set ppo.entropy_cost=0.005 --set ppo.num_minibatches=8 --set ppo.num_updates_per_batch=2 \
  --set ppo.num_timesteps=${STEPS:-480000000} \
  --set refine.share=${SHARE:-0.22} --set refine.termination=-100 --set refine.tracking_ang_vel=1.5 \
  --set refine.turn_in_place_prob=0.3 --set refine.fast_command_prob=0.3 \
  --set refine.learning_rate=1e-4 --set refine.entropy_cost=0.003 2>&1 | tee "$OUT/train_go2.log"
echo "the command: $(( $(date +%s) - t0 )) s" | tee "$OUT/time.txt"
tar czf "$OUT/go2.tgz" --exclude=tb --exclude=checkpoints -C /tmp/runs go2
tar czf "$OUT/go2-checkpoints.tgz" -C /tmp/runs go2/checkpoints  # resumable if cut (if under 16 MiB)
