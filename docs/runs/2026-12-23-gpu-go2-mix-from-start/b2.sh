#!/bin/bash
# The B2 from scratch in one command (ran in session 26 with MAX_MIN=9.6 STEPS=320000000:
# ../2026-12-23-gpu-b2-one-command/): its 2026-12-14 scratch recipe (termination
# -2, tracking 1.5, pushes <= 0.75 m/s, entropy 0.005, 8 x 2), the refining's command mix from
# the start, and its last share refined in the same program as the Go2's gpu preset is (a dear
# fall, both tracking terms 1.5, lr 1e-4, entropy 0.003). About 330M steps fit ten minutes at
# the B2's 0.7M env steps/s. benchmarks/gpu_locomotion.sh trains it for 9.2 minutes (MAX_MIN
# less its 0.7-minute margin) and leaves $OUT/loco-b2.tgz and train_locomotion.log. Run on the
# device machine after the wheel install line. MORE_SET: further --set items (session 27:
# MORE_SET="--set env.policy_lin_vel=true").
set -euo pipefail
ROBOTS=b2 MAX_MIN=${MAX_MIN:-9.9} EXTRA_SET="--set env.push_max_speed=0.75 --set env.rewards.termination=-2 \
  --set env.rewards.tracking_lin_vel=1.5 --set ppo.entropy_cost=0.005 --set ppo.num_minibatches=8 \
  --set ppo.num_updates_per_batch=2 --set env.fast_command_prob=0.3 --set env.turn_in_place_prob=0.3 \
  --set ppo.num_timesteps=${STEPS:-330000000} --set refine.share=${SHARE:-0.2} --set refine.termination=-100 \
  --set refine.tracking_ang_vel=1.5 --set refine.learning_rate=1e-4 --set refine.entropy_cost=0.003 ${MORE_SET:-}" \
  exec bash benchmarks/gpu_locomotion.sh
