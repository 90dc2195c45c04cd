#!/bin/bash
# The CPU evaluation protocol of a trained locomotion run (docs/benchmarks.md, fifth session on):
# `lovon eval locomotion` on MJX, 256 episodes of 10 s at seeds 0, 1 and 2 with pushes up to
# 0.5 m/s, 256 episodes with pushes up to 1.0 m/s, and 128 without pushes. Each variant
# evaluates a copy of the run (its policy, and its config with push_max_speed changed).
# EVAL_ENV (JSON) replaces env fields in every variant, e.g. to evaluate a run trained on wider
# payloads with the standard ones: EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'.
# SEEDS: the push-0.5 eval's seeds (default 0 1 2; the shipped policies' 13 seeds, 3,328
# episodes: SEEDS="$(seq 0 12)").
# Each eval leaves OUT_DIR/RESULT/ and its RESULT.json and RESULT.md beside it, the flat files
# that the records keep and pooled_falls.py pools (copied by hand before 2026-12-24).
# Usage, with `lovon` on PATH:  bash benchmarks/locomotion_eval.sh RUN NAME [OUT_DIR]
set -euo pipefail
RUN=$1; NAME=$2; OUTD=${3:-runs/loco_eval}
mkdir -p "$OUTD"
export EVAL_ENV=${EVAL_ENV:-'{}'}
for P in 0.5 1.0 none; do
  D=/tmp/$NAME-p$P; rm -rf "$D"; mkdir -p "$D"; cp -r "$RUN/policy" "$D/"
  python3 -c "
import json, os; c=json.load(open('$RUN/config.json')); env=c['config']['env']
env.update(json.loads(os.environ['EVAL_ENV']))
if '$P' != 'none': env['push_max_speed']=float('$P')
json.dump(c, open('$D/config.json','w'))"
done
evaluate() {  # evaluate RESULT ARGS...: OUT_DIR/RESULT/ and, for the records and pooled_falls.py,
  # its figures beside it as RESULT.json and RESULT.md
  lovon eval locomotion "${@:2}" --out "$OUTD/$1" > "$OUTD/$1.log" 2>&1
  cp "$OUTD/$1/locomotion_eval.json" "$OUTD/$1.json" && cp "$OUTD/$1/report.md" "$OUTD/$1.md"
}
for S in ${SEEDS:-0 1 2}; do
  evaluate "$NAME-p0.5-seed$S" "/tmp/$NAME-p0.5" --episodes 256 --seed $S
done
evaluate "$NAME-p1.0" "/tmp/$NAME-p1.0" --episodes 256
evaluate "$NAME-nopush" "/tmp/$NAME-pnone" --episodes 128 --set pushes=false
