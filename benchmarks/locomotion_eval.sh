#!/bin/bash
# The CPU evaluation protocol of a trained locomotion run (docs/benchmarks.md, fifth session on):
# `lovon eval locomotion` on MJX, 256 episodes of 10 s at seeds 0, 1 and 2 with pushes up to
# 0.5 m/s, 256 episodes with pushes up to 1.0 m/s, and 128 without pushes. Each variant
# evaluates a copy of the run (its policy, and its config with push_max_speed changed).
# EVAL_ENV (JSON) replaces env fields in every variant, e.g. to evaluate a run trained on wider
# payloads with the standard ones: EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'.
# SEEDS: the push-0.5 eval's seeds (default 0 1 2; the shipped policies' 13 seeds, 3,328
# episodes: SEEDS="$(seq 0 12)").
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
for S in ${SEEDS:-0 1 2}; do
  lovon eval locomotion "/tmp/$NAME-p0.5" --episodes 256 --seed $S --out "$OUTD/$NAME-p0.5-seed$S" > "$OUTD/$NAME-p0.5-seed$S.log" 2>&1
done
lovon eval locomotion "/tmp/$NAME-p1.0" --episodes 256 --out "$OUTD/$NAME-p1.0" > "$OUTD/$NAME-p1.0.log" 2>&1
lovon eval locomotion "/tmp/$NAME-pnone" --episodes 128 --set pushes=false --out "$OUTD/$NAME-nopush" > "$OUTD/$NAME-nopush.log" 2>&1
