#!/bin/bash
# the H100 20-call fine-tune with the speed hold and the tracking reward, on the held-out scenes
cd /work/main
for s in moving static pushed displaced multigoal; do
  [ -f runs/gpu_ft_hold_eval/$s/results.json ] && continue
  t0=$(date +%s)
  /work/venv/bin/lovon eval navigation --policy runs/gpu_ft_hold/navigation --robot go2 --episodes 100 --seed 0 --scenario $s --out runs/gpu_ft_hold_eval/$s > runs/gpu_ft_hold_eval_$s.log 2>&1
  echo "$s $(( $(date +%s) - t0 )) s" >> runs/gpu_ft_hold_eval_times.txt
done
