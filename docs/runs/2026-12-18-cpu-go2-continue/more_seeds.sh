#!/bin/bash
# More seeds of the protocol's push-0.5 eval for the shipped Go2 (a tighter fall-rate estimate)
cd /work/main; export PATH=/work/venv/bin:$PATH
for S in 3 4 5 6 7 8 9 10 11 12; do
  lovon eval locomotion /tmp/go2-shipped-p0.5 --episodes 256 --seed $S --out runs/loco_eval_s18/go2-shipped-p0.5-seed$S > runs/loco_eval_s18/go2-shipped-p0.5-seed$S.log 2>&1
done
echo done > runs/loco_eval_s18/more_seeds.done
