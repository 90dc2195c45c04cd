#!/bin/bash
# The whole pipeline on one GPU (`lovon train --preset PRESET --robot ROBOT`, the shipped walking
# policy, no videos: a device machine has no GL libraries unless they are carried), cut by
# `--max-minutes` so each command ends inside the device's 10-minute limit. Run the same command
# again on the same warm machine (RUN lives in /tmp there) and the pipeline goes on from its
# last checkpoint. On a fresh machine, CARRIED (a folder holding an earlier command's
# language.tgz) gives the finished language stage back; a fine-tune in progress starts over.
# Once the pipeline has finished, the pretrained L2MM is evaluated on the same held-out scenes
# (the baseline the fine-tuning must beat) unless the fine-tune kept it, and the bundle, the
# summaries and the evaluations are tarred into $OUT (records.tgz, bundle.tgz). Usage on the
# device machine, after the wheel install line:
#   BUDGET_S=560 EPOCHS=10 bash benchmarks/gpu_pipeline.sh
# Room: the device takes 64 MiB of working tree and carries. The tree (20.0 MB with
# bundles/go2-gpu) and the wheels (38.9 MB) leave no room for a language.tgz of the base
# L2MM (12.9 MB): without CARRIED the language stage is trained again (10 epochs: about 3
# minutes on an H100). To fine-tune a finished language stage instead, export it as a
# float16 bundle (`lovon export LANGUAGE_RUN --out .carry/pretrained --robot go2 --weights
# float16`, 7.7 MB), drop the wheels of pyopengl and glfw (rendering only: 3.4 MB), carry
# both and run `lovon train navigation --from .carry/pretrained --preset gpu ...` on the
# device (docs/benchmarks.md, "Eleventh session").
set -uo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
RUN=${RUN:-/tmp/run_gpu_pipeline}
PRESET=${PRESET:-gpu}
ROBOT=${ROBOT:-go2}
BUDGET_S=${BUDGET_S:-560}
EPOCHS=${EPOCHS:-10}
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
t0=$(date +%s)
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$OUT/device.txt" 2>&1
if [ ! -d "$RUN/language" ] && [ -f "${CARRIED:-/nonexistent}/language.tgz" ]; then
  mkdir -p "$RUN" && tar xzf "$CARRIED/language.tgz" -C "$RUN" && echo "language stage carried in" | tee -a "$OUT/pipeline.log"
fi
# the limit leaves time for one more eval scenario (it is checked between scenarios) and the tars
minutes=$(python3 -c "print(round(($BUDGET_S - 150 - ($(date +%s) - $t0)) / 60, 2))")
timeout "$(( BUDGET_S - 40 - ($(date +%s) - t0) ))" lovon train --preset "$PRESET" --robot "$ROBOT" --out "$RUN" \
  --max-minutes "$minutes" --set locomotion_source=shipped --set language.optim.epochs="$EPOCHS" \
  --set eval.video=false ${EXTRA_SET:-} 2>&1 | tee -a "$OUT/pipeline.log"
echo "pipeline exit ${PIPESTATUS[0]} after $(( $(date +%s) - t0 )) s" | tee -a "$OUT/pipeline.log"
for f in navigation/metrics.jsonl navigation/summary.json; do
  [ -f "$RUN/$f" ] && cp "$RUN/$f" "$OUT/${f//\//-}"
done
# the finished language stage without its checkpoints or data: what a fresh machine needs
[ -f "$RUN/language/summary.json" ] && [ ! -f "${CARRIED:-/nonexistent}/language.tgz" ] && \
  tar czf "$OUT/language.tgz" -C "$RUN" --exclude=checkpoints --exclude=data --exclude=tb language
# the fine-tuned stage likewise, once finished: the eval and the export can then go on anywhere
python3 -c "import json, sys; sys.exit(not json.load(open('$RUN/navigation/summary.json')).get('finished'))" 2>/dev/null && \
  tar czf "$OUT/navigation.tgz" -C "$RUN" --exclude=checkpoints --exclude=tb navigation config.json
[ -f "$RUN/summary.json" ] || exit 0
# the pipeline's own eval settings, from its config: the same scenes (episodes, seed,
# scenarios), base and walking policy
read -r episodes seed kinematic scenarios < <(python3 -c "import json; e = json.load(open('$RUN/config.json'))['config']['eval']
print(e['episodes'], e['seed'], '--kinematic' if e['kinematic'] else '-', ' '.join(e['scenarios']))")
[ "$kinematic" = - ] && kinematic=
kept=$(python3 -c "import json; print(int(json.load(open('$RUN/navigation/best.json'))['call'] < 0))" 2>/dev/null || echo 0)
for scenario in $scenarios; do
  [ "$kept" = 1 ] && break  # the fine-tune kept the pretrained L2MM: eval/ is its evaluation
  target="$RUN/pretrained-eval/$scenario"
  [ -f "$target/results.json" ] || lovon eval navigation --policy "$RUN/language" --robot "$ROBOT" \
    --episodes "$episodes" --seed "$seed" $kinematic --scenario "$scenario" \
    --locomotion-policy "$RUN/locomotion/policy" --out "$target" > /dev/null
done
mkdir -p "$RUN/pretrained-eval"
# $OUT takes 8 files at most: the records in one archive, the bundle in another
tar czf "$OUT/records.tgz" -C "$RUN" --exclude='*.mp4' summary.md summary.json config.json eval pretrained-eval \
  navigation/best.json navigation/config.json
tar czf "$OUT/bundle.tgz" -C "$RUN" bundle
