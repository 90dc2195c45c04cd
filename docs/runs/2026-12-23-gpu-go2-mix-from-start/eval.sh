#!/bin/bash
# Session 25's check of the Go2 with the command mix from the start (runs/s25/go2, unpacked
# from go2.tgz): seed 0 of the locomotion eval protocol's push-0.5 eval (payloads -1 to 3 kg),
# 256 episodes; its plain-MuJoCo sweep showed no backwards walking, so the other seeds were not run.
cd /work/main; export PATH=/work/venv/bin:$PATH
D=/tmp/go2mix-p0.5; rm -rf $D; mkdir -p $D runs/s25/eval; cp -r runs/s25/go2/policy $D/
python3 -c "
import json; c=json.load(open('runs/s25/go2/config.json')); env=c['config']['env']
env.update({'added_base_mass_range': [-1.0, 3.0], 'push_max_speed': 0.5}); json.dump(c, open('$D/config.json','w'))"
lovon eval locomotion $D --episodes 256 --seed 0 --out runs/s25/eval/go2mix-p0.5-seed0
