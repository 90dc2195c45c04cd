#!/bin/bash
# A probe for a shorter first part: the 2026-12-14 one-command recipe with 30 % fast walks and
# 30 % turns on the spot from the start (no refining), cut by --max-minutes; is backwards walking
# learnt earlier than the 325M-376M steps of v1 and v2? Results under $OUT.
set -euo pipefail
OUT=${OUT:-/tmp/out}
t0=$(date +%s)
lovon train locomotion --preset gpu --robot go2 --out /tmp/runs/go2-fast-mix --max-minutes "${MAX_MIN:-5.5}" \
  --set env.push_max_speed=0.75 --set env.rewards.termination=-10 --set env.rewards.tracking_lin_vel=1.5 \
  --set ppo.entropy_cost=0.005 --set ppo.num_minibatches=8 --set ppo.num_updates_per_batch=2 \
  --set ppo.num_timesteps=445000000 --set refine.share=0 \
  --set env.fast_command_prob=0.3 --set env.turn_in_place_prob=0.3 2>&1 | tee "$OUT/train_go2_fast_mix.log"
echo "the command: $(( $(date +%s) - t0 )) s" | tee "$OUT/time_fast_mix.txt"
tar czf "$OUT/go2-fast-mix.tgz" --exclude=tb --exclude=checkpoints -C /tmp/runs go2-fast-mix
