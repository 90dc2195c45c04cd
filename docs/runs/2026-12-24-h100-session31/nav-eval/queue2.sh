#!/bin/bash
cd /work/main; export PATH=/work/venv/bin:$PATH
E=runs/s31/nav-eval
run() {  # run NAME BUNDLE SCENARIO SEED
  [ -f $E/$1/results.json ] && return
  lovon eval navigation --policy $2 --robot go2 --scenario $3 --episodes 100 --seed $4 --out $E/$1 > $E/$1.log 2>&1
}
F=runs/s31/nav-dev/ft-bundle; B=runs/s31/lang-dev/base-bundle
run ft-displaced-s0 $F displaced 0
run ft-pushed-s0 $F pushed 0
run base-static-s0 $B static 0
run base-pushed-s0 $B pushed 0
run base-displaced-s0 $B displaced 0
run base-multigoal-s0 $B multigoal 0
echo done > $E/queue2.done
