#!/bin/bash
# Language-stage GPU run: throughput benchmarks (gpu preset in bf16, paper preset in float32),
# then the gpu preset end to end (1M samples, base L2MM, up to 25 epochs: as many as fit the
# time budget, so the command ends inside the device's 10-minute limit), then the held-out
# evaluation (BENCH=0 leaves it to `lovon eval language` elsewhere). Results go to $OUT,
# with the run (without data/, checkpoints/ and tb/: what the fine-tune, `lovon eval` and
# `lovon export` need) as language.tgz and the L2MM exported for ROBOT as a float16 bundle
# (base-bundle.tgz). Usage on the device machine, after the wheel install line:
#   BUDGET_S=540 bash benchmarks/gpu_language.sh
# BENCH=0 skips the benchmarks and EPOCHS=N fixes the epochs instead of fitting them.
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
RUN=${RUN:-/tmp/run_gpu_language}
ROBOT=${ROBOT:-go2}
BUDGET_S=${BUDGET_S:-540}
t0=$(date +%s)
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt"
if [ "${BENCH:-1}" = 1 ]; then
  lovon bench language --set preset=gpu --out "$OUT/bench_gpu_base_bf16.json"
  if [ "${PAPER_BENCH:-1}" = 1 ]; then
    lovon bench language --set preset=paper --out "$OUT/bench_paper_base_f32.json"
  fi
fi
left=$(( BUDGET_S - ($(date +%s) - t0) - 90 ))
epochs=${EPOCHS:-$(python3 -c "
import json; b = json.load(open('$OUT/bench_gpu_base_bf16.json'))
print(max(1, min(25, int($left * b['samples_per_s'] * 0.8 / 800_000))))")}
echo "training $epochs epochs in the ${left}s left" | tee "$OUT/train_gpu.log"
start=$(date +%s)
lovon train language --preset gpu --set optim.epochs=$epochs --out "$RUN" 2>&1 | tee -a "$OUT/train_gpu.log"
echo "train wall_s $(( $(date +%s) - start ))" | tee -a "$OUT/train_gpu.log"
cp "$RUN/metrics.jsonl" "$RUN/summary.json" "$OUT/"
tar czf "$OUT/language.tgz" -C "$(dirname "$RUN")" --exclude=data --exclude=checkpoints --exclude=tb "$(basename "$RUN")"
lovon export "$RUN" --robot "$ROBOT" --weights float16 --out /tmp/base-bundle 2>&1 | tee -a "$OUT/train_gpu.log"
tar czf "$OUT/base-bundle.tgz" -C /tmp base-bundle
if [ "${BENCH:-1}" = 1 ]; then lovon eval language "$RUN" --out "$OUT"; fi
