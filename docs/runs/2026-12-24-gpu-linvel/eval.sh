#!/bin/bash
# Session 27's check of the two runs whose policy sees its velocity (runs/s27/loco-go2 and
# runs/s27/loco-b2, unpacked from loco-ROBOT.tgz): the locomotion eval protocol
# (benchmarks/locomotion_eval.sh, payloads -1 to 3 kg) and seeds 3-12 of its push-0.5 eval,
# the same 3,328 pushed episodes as the shipped policies' 13 seeds. (It ran as the protocol,
# then a loop over seeds 3-12 of the same command; SEEDS runs the same 13 evals.)
cd /work/main; export PATH=/work/venv/bin:$PATH
E=runs/s27/eval; mkdir -p $E
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
for R in go2 b2; do
  SEEDS="$(seq 0 12)" bash benchmarks/locomotion_eval.sh runs/s27/loco-$R $R-linvel $E
done
echo done > $E/eval.done
