#!/bin/bash
# Session 29 (2-core CPU, jax 0.10.2): the cpu language preset pretrained on session 28's 150,000
# drawn inputs plus the person-target samples of a second draw (relabel.py), the follow
# teacher's labels for person targets only; then the same held-out evals as
# ../2026-12-24-cpu-follow-labels/run.sh (whose rules and follow rows this compares with).
set -euo pipefail
cd /work/main; export PATH=/work/venv/bin:$PATH; F=runs/s29/fp; R=person
python docs/runs/2026-12-24-cpu-follow-person/relabel.py runs/s28/fl/lang-rules/data 1200000 $F/data-person
lovon train language --preset cpu --data $F/data-person --out $F/lang-$R
lovon eval navigation --policy $F/lang-$R --scenario moving --episodes 100 --seed 0 --out $F/eval-$R-moving-physics
lovon eval navigation --policy $F/lang-$R --scenario moving --episodes 100 --seed 1 --out $F/eval-$R-moving-physics-s1
for S in multigoal displaced moving static pushed; do
  lovon eval navigation --policy $F/lang-$R --kinematic --scenario $S --episodes 100 --seed 0 --out $F/eval-$R-$S
done
# Then the preset as it now is (train/presets.py: generator.teacher=follow, followed_prob=0.1),
# drawn and labelled inside `lovon train language`, and the same evals:
F=runs/s29/fp2; R=cpu
lovon train language --preset cpu --out $F/lang-$R
lovon eval language $F/lang-$R --out $F/lang-eval
lovon eval navigation --policy $F/lang-$R --scenario moving --episodes 100 --seed 0 --out $F/eval-$R-moving-physics
lovon eval navigation --policy $F/lang-$R --scenario moving --episodes 100 --seed 1 --out $F/eval-$R-moving-physics-s1
for S in multigoal displaced moving static pushed; do
  lovon eval navigation --policy $F/lang-$R --kinematic --scenario $S --episodes 100 --seed 0 --out $F/eval-$R-$S
done
# and `python docs/runs/2026-12-24-cpu-follow-person/table.py > docs/runs/2026-12-24-cpu-follow-person/table.txt`
