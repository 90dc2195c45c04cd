#!/bin/bash
# The CPU evaluation protocol of a trained locomotion run (docs/benchmarks.md, fifth session on):
# `lovon eval locomotion` on MJX, 256 episodes of 10 s at seeds 0, 1 and 2 with pushes up to
# 0.5 m/s, 256 episodes with pushes up to 1.0 m/s, and 128 without pushes. Each pushed variant
# evaluates a copy of the run (its policy, and its config with push_max_speed changed).
# Usage, with `lovon` on PATH:  bash benchmarks/locomotion_eval.sh RUN NAME [OUT_DIR]
set -euo pipefail
RUN=$1; NAME=$2; OUTD=${3:-runs/loco_eval}
mkdir -p "$OUTD"
for P in 0.5 1.0; do
  D=/tmp/$NAME-p$P; rm -rf "$D"; mkdir -p "$D"; cp -r "$RUN/policy" "$D/"
  python3 -c "
import json; c=json.load(open('$RUN/config.json')); c['config']['env']['push_max_speed']=$P; json.dump(c, open('$D/config.json','w'))"
done
for S in 0 1 2; do
  lovon eval locomotion "/tmp/$NAME-p0.5" --episodes 256 --seed $S --out "$OUTD/$NAME-p0.5-seed$S" > "$OUTD/$NAME-p0.5-seed$S.log" 2>&1
done
lovon eval locomotion "/tmp/$NAME-p1.0" --episodes 256 --out "$OUTD/$NAME-p1.0" > "$OUTD/$NAME-p1.0.log" 2>&1
lovon eval locomotion "$RUN" --episodes 128 --set pushes=false --out "$OUTD/$NAME-nopush" > "$OUTD/$NAME-nopush.log" 2>&1
