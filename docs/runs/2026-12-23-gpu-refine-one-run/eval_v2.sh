#!/bin/bash
# Run v2 (its refining from 325M steps instead of v1's 376M): seeds 0-2 of the push-0.5 eval
# only, after the protocol's variants of runs/s24/go2-onerun2 are written by locomotion_eval.sh.
cd /work/main; export PATH=/work/venv/bin:$PATH
E=runs/s24/eval; mkdir -p $E
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
bash benchmarks/locomotion_eval.sh runs/s24/go2-onerun2 go2-onerun2 $E
echo done > $E/eval_v2.done
