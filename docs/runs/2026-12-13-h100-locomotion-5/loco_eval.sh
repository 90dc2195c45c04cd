#!/bin/bash
# usage: loco_eval.sh RUN NAME : 256-episode MJX evals of RUN's policy on this CPU under pushes <= 0.5 and
# <= 1.0 m/s (a copy of the run's config with push_max_speed changed), and 128 episodes without pushes
source /work/venv/bin/activate
RUN=$1; NAME=$2; OUTD=/work/main/runs/loco_eval; mkdir -p $OUTD
for P in 0.5 1.0; do
  D=/tmp/$NAME-p$P; rm -rf $D; mkdir -p $D; cp -r $RUN/policy $D/; 
  python3 -c "
import json,sys; c=json.load(open('$RUN/config.json')); c['config']['env']['push_max_speed']=$P; json.dump(c, open('$D/config.json','w'))"
  lovon eval locomotion $D --episodes 256 --seconds 10 --out $OUTD/$NAME-p$P > $OUTD/$NAME-p$P.log 2>&1
done
lovon eval locomotion $RUN --episodes 128 --seconds 10 --set pushes=false --out $OUTD/$NAME-nopush > $OUTD/$NAME-nopush.log 2>&1
