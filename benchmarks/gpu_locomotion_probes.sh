#!/bin/bash
# Short locomotion runs from scratch, one after another in one device command, each cut by
# --max-minutes: which recipe learns its gaits soonest in wall clock? One variant per line of
# VARIANTS: a name, then its --set items (on top of the gpu preset, its refining off). Each
# run's metrics.jsonl carries the per-command tracking errors (track/*), and
# benchmarks/gait_onsets.py reads when each gait came. Usage on the device machine, after the
# wheel install line:
#   ROBOT=go2 MINUTES=4.4 VARIANTS=$'preset\nmb32u4 ppo.num_minibatches=32 ppo.num_updates_per_batch=4' \
#     bash benchmarks/gpu_locomotion_probes.sh
# Results: $OUT/NAME.tgz per variant (NAME/: metrics.jsonl, config.json, summary.json,
# train.log), one file each because the device returns at most 8 files; unpack them with
# `for f in *.tgz; do tar xzf $f; done` before gait_onsets.py.
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
ROBOT=${ROBOT:-go2}
PRESET=${PRESET:-gpu}  # test: a CPU check of the script itself
MINUTES=${MINUTES:-4.4}
(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt") || true
while read -r name items; do
  [ -z "$name" ] && continue
  sets=()
  for item in $items; do sets+=(--set "$item"); done
  mkdir -p "/tmp/probe_results/$name"
  lovon train locomotion --preset "$PRESET" --robot "$ROBOT" --out "/tmp/probes/$name" \
    --max-minutes "$MINUTES" --set refine.share=0 "${sets[@]}" > "/tmp/probe_results/$name/train.log" 2>&1 \
    || echo "$name: the run failed (see $name/train.log)"
  for f in metrics.jsonl config.json summary.json; do
    cp "/tmp/probes/$name/$f" "/tmp/probe_results/$name/" 2>/dev/null || true
  done
  tar czf "$OUT/$name.tgz" -C /tmp/probe_results "$name"
done <<< "$VARIANTS"
