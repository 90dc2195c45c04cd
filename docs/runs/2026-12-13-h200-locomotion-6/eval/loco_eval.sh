# What ran (the protocol is benchmarks/locomotion_eval.sh); RUN: this folder's GPU run, unpacked under runs/gpu9
bash benchmarks/locomotion_eval.sh runs/gpu9/loco-go2 go2s9 runs/loco_eval
