#!/bin/bash
# Same-machine before/after: the shipped Go2 and its CPU continuation, the locomotion eval protocol
cd /work/main
export PATH=/work/venv/bin:$PATH
while ! grep -q "^rc=" runs/go2_cont_cpu.log; do sleep 10; done
rm -rf /tmp/go2_shipped_run && mkdir -p /tmp/go2_shipped_run && cp runs/go2_cont_cpu/config.json /tmp/go2_shipped_run/ && cp -r robots/go2/policy /tmp/go2_shipped_run/
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
t0=$(date +%s)
bash benchmarks/locomotion_eval.sh runs/go2_cont_cpu go2-cont runs/loco_eval_s18
t1=$(date +%s)
bash benchmarks/locomotion_eval.sh /tmp/go2_shipped_run go2-shipped runs/loco_eval_s18
t2=$(date +%s)
echo "continued $((t1-t0)) s, shipped $((t2-t1)) s" > runs/loco_eval_s18/times.txt
