#!/bin/bash
# Session 23's checks of the two device runs (runs/s23/ is where their tarballs were unpacked):
# the locomotion eval protocol (benchmarks/locomotion_eval.sh, payloads -1 to 3 kg) and seeds
# 3-12 of its push-0.5 eval, for the Go2 trained from scratch in one command and for the B2
# refined from its shipped policy: the same episodes as the shipped policies' 13 seeds in
# ../2026-12-23-gpu-slowturn/. The Go2's seeds 3-12 were not run: seeds 0-2 already showed
# it does not walk backwards (session 23 stopped the script there and ran the B2 part alone).
cd /work/main; export PATH=/work/venv/bin:$PATH
R=runs/s23; E=runs/s23/eval; mkdir -p $E
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
for P in go2:go2-phase2:go2-scratch b2:b2-phase2:b2-refined2; do
  ROBOT=${P%%:*}; P=${P#*:}; RUN=${P%%:*}; NAME=${P#*:}
  bash benchmarks/locomotion_eval.sh $R/$RUN $NAME $E
  for S in 3 4 5 6 7 8 9 10 11 12; do
    lovon eval locomotion /tmp/$NAME-p0.5 --episodes 256 --seed $S \
      --out $E/$NAME-p0.5-seed$S > $E/$NAME-p0.5-seed$S.log 2>&1
  done
done
echo done > $E/eval.done
