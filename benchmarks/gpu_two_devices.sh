#!/bin/bash
# The trainers on a machine with two GPUs (issue 5: "2 GPUs when a two-GPU machine is at
# hand"), in two device commands of under ten minutes each. On the device machine, after the
# wheel install line:
#   PART=check bash benchmarks/gpu_two_devices.sh   # the test presets on 1 GPU, then on 2
#   PART=bench bash benchmarks/gpu_two_devices.sh   # PPO throughput: 1 GPU, 2 GPUs (same envs, twice the envs)
# check: `lovon train locomotion --preset test` on GPU 0 and on GPUs 0,1 (each summary.json
# says its num_devices; the two runs' last-call figures should agree up to the reduction
# order), then the whole `lovon train --preset test` pipeline on both GPUs.
# bench: `lovon bench locomotion` (Go2, gpu preset) on one GPU with 8192 envs and on two
# with 8192 and 16384. Results under $OUT.
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt") || true
case "${PART:-check}" in
  check)
    for gpus in 0 0,1; do
      CUDA_VISIBLE_DEVICES=$gpus lovon train locomotion --preset test --robot go2 \
        --out "/tmp/two/loco-$gpus" > "$OUT/loco-$gpus.log" 2>&1
      cp "/tmp/two/loco-$gpus/summary.json" "$OUT/loco-$gpus-summary.json"
    done
    python3 - "$OUT" <<'PY'
import json, sys
one, two = (json.load(open(f"{sys.argv[1]}/loco-{g}-summary.json")) for g in ("0", "0,1"))
print("num_devices:", one["num_devices"], two["num_devices"])
for key in ("loss/total_loss", "loss/v_loss", "reward/total", "env/fall"):
    print(f"{key}: one GPU {one['last'][key]:.6g}, two GPUs {two['last'][key]:.6g}")
PY
    CUDA_VISIBLE_DEVICES=0,1 timeout 330 lovon train --preset test --robot go2 --out /tmp/two/pipeline \
      > "$OUT/pipeline.log" 2>&1 || echo "the pipeline did not finish (see pipeline.log)"
    tail -25 "$OUT/pipeline.log"
    ;;
  bench)
    CUDA_VISIBLE_DEVICES=0 lovon bench locomotion --out "$OUT/bench-1gpu-8192.json" 2>&1 | tail -2
    CUDA_VISIBLE_DEVICES=0,1 lovon bench locomotion --out "$OUT/bench-2gpu-8192.json" 2>&1 | tail -2
    CUDA_VISIBLE_DEVICES=0,1 lovon bench locomotion --set ppo.num_envs=16384 \
      --out "$OUT/bench-2gpu-16384.json" 2>&1 | tail -2
    ;;
  *) echo "PART is check or bench"; exit 2 ;;
esac
