#!/bin/bash
# PPO throughput of the locomotion trainer under a few update schedules (`lovon bench
# locomotion`, Go2, gpu preset, 8192 envs), each written to $OUT/bench_NAME.json. One variant
# per line of VARIANTS: a name, then its --set items. Usage on the device machine, after the
# wheel install line:
#   VARIANTS=$'default\nmb8 ppo.num_minibatches=8' bash benchmarks/gpu_ppo_variants.sh
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}  # physics compiles once
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt"
while read -r name items; do
  [ -z "$name" ] && continue
  sets=()
  for item in $items; do sets+=(--set "$item"); done
  lovon bench locomotion "${sets[@]}" --out "$OUT/bench_$name.json" 2>&1 | tail -3
done <<< "$VARIANTS"
