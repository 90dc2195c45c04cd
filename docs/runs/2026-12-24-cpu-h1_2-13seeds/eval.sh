#!/bin/bash
# Session 28's check of the shipped H1-2 (robots/h1_2/policy, trained 2026-12-12 on an H100)
# under the locomotion eval protocol with the 13 seeds of the quadrupeds' evals (3,328 pushed
# episodes). The run directory is the policy beside its training run's config
# (../2026-12-12-h100-locomotion-2/h1_2/config.json), whose env (payloads -1 to 3 kg) is the
# protocol's. On the 2-core CPU: 27 min 35 s. Its flat NAME.json / NAME.md files, copied by hand
# into eval/ then, now come from the protocol itself. Then, from this folder:
#   python ../2026-12-18-cpu-go2-continue/pooled_falls.py eval h1_2-shipped 0 12 > eval/pooled.txt
cd /work/main; export PATH=/work/venv/bin:$PATH
R=runs/s28/h1_2-shipped; mkdir -p $R
cp docs/runs/2026-12-12-h100-locomotion-2/h1_2/config.json $R/ && cp -r robots/h1_2/policy $R/
SEEDS="$(seq 0 12)" bash benchmarks/locomotion_eval.sh $R h1_2-shipped runs/s28/eval
