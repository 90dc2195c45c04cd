#!/bin/bash
# Session 26's check of the one-command B2 (runs/s26/loco-b2, unpacked from loco-b2.tgz): the
# locomotion eval protocol (benchmarks/locomotion_eval.sh, payloads -1 to 3 kg) and seeds 3-12
# of its push-0.5 eval: the same episodes as the shipped B2's 13 seeds (../2026-12-23-gpu-unroll/).
# (It ran as the protocol, then a loop over seeds 3-12 of the same command; SEEDS runs the
# same 13 evals.)
cd /work/main; export PATH=/work/venv/bin:$PATH
E=runs/s26/eval; mkdir -p $E
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
SEEDS="$(seq 0 12)" bash benchmarks/locomotion_eval.sh runs/s26/loco-b2 b2-one $E
echo done > $E/eval.done
