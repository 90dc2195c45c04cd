#!/bin/bash
cd /work/main; export PATH=/work/venv/bin:$PATH
E=runs/s31/nav-eval
run() {  # run NAME BUNDLE SCENARIO SEED
  [ -f $E/$1/results.json ] && return
  lovon eval navigation --policy $2 --robot go2 --scenario $3 --episodes 100 --seed $4 --out $E/$1 > $E/$1.log 2>&1
}
for S in 0 1; do run ft-moving-s$S runs/s31/nav-dev/ft-bundle moving $S; done
for S in 0 1; do run base-moving-s$S runs/s31/lang-dev/base-bundle moving $S; done
run ft-static-s0 runs/s31/nav-dev/ft-bundle static 0
run ft-multigoal-s0 runs/s31/nav-dev/ft-bundle multigoal 0
echo done > $E/queue.done
