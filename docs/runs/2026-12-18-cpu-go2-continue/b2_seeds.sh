#!/bin/bash
# The shipped B2 over seeds 0-12 of the push-0.5 eval (its run's env, pushes up to 0.5 m/s)
cd /work/main; export PATH=/work/venv/bin:$PATH
for S in 0 1 2 3 4 5 6 7 8 9 10 11 12; do
  lovon eval locomotion /tmp/b2-p0.5 --episodes 256 --seed $S --out runs/loco_eval_s18/b2-shipped-p0.5-seed$S > runs/loco_eval_s18/b2-shipped-p0.5-seed$S.log 2>&1
done
echo done > runs/loco_eval_s18/b2_seeds.done
