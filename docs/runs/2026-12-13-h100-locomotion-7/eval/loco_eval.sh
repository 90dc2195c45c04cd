# What ran (the protocol is benchmarks/locomotion_eval.sh); RUN: this folder's loco-go2.tgz, unpacked under runs/gpu10
bash benchmarks/locomotion_eval.sh runs/gpu10/loco-go2 go2s10 runs/loco_eval
