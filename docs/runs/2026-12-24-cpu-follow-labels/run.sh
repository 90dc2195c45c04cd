#!/bin/bash
# Session 28 (2-core CPU, jax 0.10.2): the cpu language preset pretrained twice on the same
# 150,000 drawn inputs, once labelled by the rules (the preset as it is) and once relabelled by
# the follow teacher (relabel.py), then both evaluated on 100 held-out scenes per row with the
# shipped Go2 (full physics) or the kinematic base. Each pretraining took 18 min 45 s with the
# other beside it; each eval 2-4 min. Then `python docs/runs/2026-12-24-cpu-follow-labels/table.py`.
set -euo pipefail
cd /work/main; export PATH=/work/venv/bin:$PATH; F=runs/s28/fl
lovon train language --preset cpu --out $F/lang-rules
python docs/runs/2026-12-24-cpu-follow-labels/relabel.py $F/lang-rules/data $F/data-follow
lovon train language --preset cpu --data $F/data-follow --out $F/lang-follow
for R in rules follow; do
  lovon eval navigation --policy $F/lang-$R --kinematic --scenario moving --episodes 100 --seed 0 --out $F/eval-$R-moving
  lovon eval navigation --policy $F/lang-$R --scenario moving --episodes 100 --seed 0 --out $F/eval-$R-moving-physics
  lovon eval navigation --policy $F/lang-$R --scenario moving --episodes 100 --seed 1 --out $F/eval-$R-moving-physics-s1
  for S in static multigoal displaced pushed; do
    lovon eval navigation --policy $F/lang-$R --kinematic --scenario $S --episodes 100 --seed 0 --out $F/eval-$R-$S
  done
done
