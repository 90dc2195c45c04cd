#!/bin/bash
# B2 navigation under the new B2 policy: full physics, held-out, 100 episodes, seed 0.
POLICY=$1; NAME=$2
for S in static pushed moving displaced multigoal; do
  /usr/bin/time -f "$NAME $S %e s" -a -o runs/s15/b2nav_times.txt \
    lovon eval navigation --policy $POLICY --robot b2 --split heldout --episodes 100 --scenario $S --seed 0 \
    --out runs/s15/b2nav/b2-$NAME-$S > runs/s15/b2nav_$NAME-$S.log 2>&1
done
