#!/bin/bash
# Session 26's check of the one-command B2 (runs/s26/loco-b2, unpacked from loco-b2.tgz): the
# locomotion eval protocol (benchmarks/locomotion_eval.sh, payloads -1 to 3 kg) and seeds 3-12
# of its push-0.5 eval: the same episodes as the shipped B2's 13 seeds (../2026-12-23-gpu-unroll/).
cd /work/main; export PATH=/work/venv/bin:$PATH
E=runs/s26/eval; mkdir -p $E
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
bash benchmarks/locomotion_eval.sh runs/s26/loco-b2 b2-one $E
for S in 3 4 5 6 7 8 9 10 11 12; do
  lovon eval locomotion /tmp/b2-one-p0.5 --episodes 256 --seed $S \
    --out $E/b2-one-p0.5-seed$S > $E/b2-one-p0.5-seed$S.log 2>&1
done
echo done > $E/eval.done
