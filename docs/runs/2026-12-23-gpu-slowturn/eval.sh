#!/bin/bash
# Session 22's checks of the Go2 and B2 refined on an H100 with slow turns kept in the mix:
# 1. the shipped navigator (bundles/go2-gpu) on 100 held-out multigoal and displaced scenes
#    (seed 0, full physics) with the new Go2 and with the shipped one (session 22 ran the
#    shipped Go2's displaced eval last, after the locomotion evals);
# 2. the locomotion eval protocol (benchmarks/locomotion_eval.sh, payloads -1 to 3 kg) and
#    seeds 3-12 of its push-0.5 eval, for the Go2 and then the B2: the same episodes as the
#    shipped policies' 13 seeds in ../2026-12-18-cpu-go2-continue/.
cd /work/main; export PATH=/work/venv/bin:$PATH
R=runs/s22; E=runs/s22/eval; mkdir -p $E $R/go2-old/policy
for F in policy.json policy.safetensors; do  # the Go2 shipped before this session
  git show 65d0c26:robots/go2/policy/$F > $R/go2-old/policy/$F
done
for P in multigoal:new:$R/go2-phase2/policy multigoal:shipped:$R/go2-old/policy \
         displaced:new:$R/go2-phase2/policy displaced:shipped:$R/go2-old/policy; do
  S=${P%%:*}; P=${P#*:}
  lovon eval navigation --policy bundles/go2-gpu --robot go2 --scenario $S --episodes 100 \
    --seed 0 --locomotion-policy ${P#*:} --out $E/nav-$S-${P%%:*} > $E/nav-$S-${P%%:*}.log 2>&1
done
export EVAL_ENV='{"added_base_mass_range": [-1.0, 3.0]}'
for ROBOT in go2 b2; do
  bash benchmarks/locomotion_eval.sh $R/$ROBOT-phase2 $ROBOT-slowturn $E
  for S in 3 4 5 6 7 8 9 10 11 12; do
    lovon eval locomotion /tmp/$ROBOT-slowturn-p0.5 --episodes 256 --seed $S \
      --out $E/$ROBOT-slowturn-p0.5-seed$S > $E/$ROBOT-slowturn-p0.5-seed$S.log 2>&1
  done
done
echo done > $E/eval.done
