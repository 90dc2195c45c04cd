#!/bin/bash
# the float16 bundle of the speed-hold fine-tune on the sim back-end, held-out scenes 0..4
cd /work/main
for s in 0 1 2 3 4; do
  /work/venv/bin/lovon run --bundle runs/bundle_hold16 --robot go2 --backend sim --scene heldout:$s --max-steps 2000 --out runs/hold_sim/heldout$s > runs/hold_sim_$s.log 2>&1
  echo "heldout:$s exit $?" >> runs/hold_sim_times.txt
done
