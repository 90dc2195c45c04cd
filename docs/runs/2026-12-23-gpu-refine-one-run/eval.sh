#!/bin/bash
# Session 24's check of the Go2 trained in one command (runs/s24/go2-onerun, unpacked from
# go2.tgz): the locomotion eval protocol (benchmarks/locomotion_eval.sh, payloads -1 to 3 kg)
# and seeds 3-12 of its push-0.5 eval: the same 3,328 episodes as the shipped policies' 13 seeds.
cd /work/main; export PATH=/work/venv/bin:$PATH
R=runs/s24; E=runs/s24/eval; mkdir -p $E
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
NAME=go2-onerun
bash benchmarks/locomotion_eval.sh $R/go2-onerun $NAME $E
for S in 3 4 5 6 7 8 9 10 11 12; do
  lovon eval locomotion /tmp/$NAME-p0.5 --episodes 256 --seed $S \
    --out $E/$NAME-p0.5-seed$S > $E/$NAME-p0.5-seed$S.log 2>&1
done
echo done > $E/eval.done
