#!/bin/bash
# Session 27's check of the two runs whose policy sees its velocity (runs/s27/loco-go2 and
# runs/s27/loco-b2, unpacked from loco-ROBOT.tgz): the locomotion eval protocol
# (benchmarks/locomotion_eval.sh, payloads -1 to 3 kg) and seeds 3-12 of its push-0.5 eval,
# the same 3,328 pushed episodes as the shipped policies' 13 seeds.
cd /work/main; export PATH=/work/venv/bin:$PATH
E=runs/s27/eval; mkdir -p $E
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
for R in go2 b2; do
  bash benchmarks/locomotion_eval.sh runs/s27/loco-$R $R-linvel $E
  for S in 3 4 5 6 7 8 9 10 11 12; do
    lovon eval locomotion /tmp/$R-linvel-p0.5 --episodes 256 --seed $S \
      --out $E/$R-linvel-p0.5-seed$S > $E/$R-linvel-p0.5-seed$S.log 2>&1
  done
done
echo done > $E/eval.done
