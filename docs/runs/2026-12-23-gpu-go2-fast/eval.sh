#!/bin/bash
# The locomotion eval protocol (benchmarks/locomotion_eval.sh) for the GPU fast-command
# refinement of the shipped Go2, then seeds 3-12 of its push-0.5 eval: the same episodes as the
# shipped Go2's 13 seeds in docs/runs/2026-12-18-cpu-go2-continue/ (payloads -1 to 3 kg).
cd /work/main; export PATH=/work/venv/bin:$PATH
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
bash benchmarks/locomotion_eval.sh runs/s20/go2-phase2 go2-gpufast runs/loco_eval_s20
for S in 3 4 5 6 7 8 9 10 11 12; do
  lovon eval locomotion /tmp/go2-gpufast-p0.5 --episodes 256 --seed $S --out runs/loco_eval_s20/go2-gpufast-p0.5-seed$S > runs/loco_eval_s20/go2-gpufast-p0.5-seed$S.log 2>&1
done
echo done > runs/loco_eval_s20/eval.done
