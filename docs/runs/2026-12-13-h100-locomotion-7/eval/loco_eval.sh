source /work/venv/bin/activate
cd /work/main
RUN=runs/gpu10/loco-go2; OUTD=runs/loco_eval; NAME=go2s10
# RUN: the run directory from this folder's loco-go2.tgz (the GPU command below), unpacked under runs/gpu10
for P in 0.5 1.0; do
  D=/tmp/$NAME-p$P; rm -rf $D; mkdir -p $D; cp -r $RUN/policy $D/
  python3 -c "
import json; c=json.load(open('$RUN/config.json')); c['config']['env']['push_max_speed']=$P; json.dump(c, open('$D/config.json','w'))"
done
for S in 0 1 2; do lovon eval locomotion /tmp/$NAME-p0.5 --episodes 256 --seed $S --out $OUTD/$NAME-p0.5-seed$S > $OUTD/$NAME-p0.5-seed$S.log 2>&1; done
lovon eval locomotion /tmp/$NAME-p1.0 --episodes 256 --out $OUTD/$NAME-p1.0 > $OUTD/$NAME-p1.0.log 2>&1
lovon eval locomotion $RUN --episodes 128 --set pushes=false --out $OUTD/$NAME-nopush > $OUTD/$NAME-nopush.log 2>&1
