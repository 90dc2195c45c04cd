source /work/venv/bin/activate; cd /work/main
for P in rules runs/lang2/language; do N=$(basename $P); for S in static pushed; do
  nice -n 5 lovon eval navigation --policy $P --robot go2 --split heldout --episodes 100 --scenario $S --seed 0 --out runs/slide/physics/$N-$S > runs/slide/physics-$N-$S.log 2>&1
  python3 -c "import json; d=json.load(open('runs/slide/physics/$N-$S/results.json')); print('$N $S', d['success_rate'], d['success_ci95'], round(d['spl'],3), d['falls_per_episode'])"
done; done
