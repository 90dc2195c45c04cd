#!/bin/bash
# Kinematic held-out evaluation of one policy on every scenario (Go2, 100 episodes, seed 0).
POLICY=$1; NAME=$2
for S in moving static pushed displaced multigoal; do
  lovon eval navigation --policy $POLICY --robot go2 --split heldout --episodes 100 --scenario $S --kinematic \
    --seed 0 --out runs/s15/ftk/$NAME-$S > runs/s15/ftk_$NAME-$S.log 2>&1
done
