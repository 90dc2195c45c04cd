#!/bin/bash
while pgrep -f b2_nav.sh > /dev/null; do sleep 10; done
for S in pushed static; do
  /usr/bin/time -f "old-b2 rules $S %e s" -a -o runs/s15/b2nav_times.txt \
    lovon eval navigation --policy rules --robot b2 --split heldout --episodes 100 --scenario $S --seed 0 \
    --locomotion-policy runs/s15/b2-shipped/policy --out runs/s15/b2nav_old/b2-rules-oldpolicy-$S > runs/s15/b2nav_old_$S.log 2>&1
done
