#!/bin/bash
# The gpu preset's one-command Go2 (445M steps, refined from 374.4M) with the refining's
# command mix from the start: 30 % fast walks and 30 % turns on the spot. Session 24's v1 learnt
# backwards and fast walking last (between 325M and 376M steps), which its linear error showed;
# does the mix teach them sooner? Run on the device machine after the wheel install line.
set -euo pipefail
OUT=${OUT:-/tmp/out}
(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt") || true
t0=$(date +%s)
lovon train locomotion --preset gpu --robot go2 --out /tmp/runs/go2 --max-minutes "${MAX_MIN:-9.3}" \
  --set env.fast_command_prob=0.3 --set env.turn_in_place_prob=0.3 2>&1 | tee "$OUT/train_go2.log"
echo "the command: $(( $(date +%s) - t0 )) s" | tee "$OUT/time.txt"
tar czf "$OUT/go2.tgz" --exclude=tb --exclude=checkpoints -C /tmp/runs go2
tar czf "$OUT/go2-checkpoints.tgz" -C /tmp/runs go2/checkpoints  # resumable if cut (if under 16 MiB)
