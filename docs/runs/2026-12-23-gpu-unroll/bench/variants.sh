set -uo pipefail
OUT=${OUT:-/tmp/out}
export JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt"
S="--set ppo.num_minibatches=8 --set ppo.num_updates_per_batch=2"
CB="--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL"
run() { name=$1; shift; echo "== $name"; ( "$@" ) 2>&1 | tail -4; }
run base lovon bench locomotion $S --out $OUT/bench_base.json
run unroll env LOVON_UNROLL_SUBSTEPS=1 lovon bench locomotion $S --out $OUT/bench_unroll.json
run cmdbuf env XLA_FLAGS="$CB" lovon bench locomotion $S --out $OUT/bench_cmdbuf.json
run cmdbuf_unroll env XLA_FLAGS="$CB" LOVON_UNROLL_SUBSTEPS=1 lovon bench locomotion $S --out $OUT/bench_cmdbuf_unroll.json
run base_again lovon bench locomotion $S --out $OUT/bench_base_again.json
for f in $OUT/bench_*.json; do echo $f; cat $f; echo; done
