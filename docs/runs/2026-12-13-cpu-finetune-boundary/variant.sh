#!/bin/bash
# usage: variant.sh NAME SEED [--set ...]  : fine-tune (cpu preset) then eval held-out kinematic, 100 ep, 5 scenarios
set -e
source /work/venv/bin/activate
export JAX_COMPILATION_CACHE_DIR=/work/main/.jax_cache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=1
NAME=$1; SEED=$2; shift 2
D=runs/hyb/$NAME
if [ "$NAME" != pretrained ]; then
  lovon train navigation --from runs/lang2/language --robot go2 --preset cpu --set ppo.seed=$SEED "$@" --out $D/finetune > $D.train.log 2>&1
  POL=$D/finetune
else
  POL=runs/lang2/language
fi
for S in static multigoal moving displaced pushed; do
  [ -f $D/$S/results.json ] || lovon eval navigation --policy $POL --robot go2 --split heldout --episodes 100 --scenario $S --kinematic --seed $SEED --out $D/$S > $D.$S.log 2>&1
done
echo done > $D/done.txt
