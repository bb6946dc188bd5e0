#!/usr/bin/env bash
# One device command of benchmark measurements left open by the issues: the env at 224x224
# (the paper's resolution) under planar physics, and end-to-end training in float32 against
# bfloat16 with the space-to-depth CNNs. Results (JSON + markdown naming the GPU) and a stamped
# log go to $OUT. Needs .whl/site.tgz (make_site_bundle.sh). Example:
#   LIMIT=400 bash scripts/device/benchmark_call.sh
# ENV_ARGS=skip or TRAIN_ARGS=skip leaves that benchmark out (the other gets the whole limit).
# KERNEL_ARGS (default skip) first runs benchmarks/ray_kernel_throughput.py with those arguments,
# in at most a third of the limit.
# Afterwards, here: copy $OUT/results/* into benchmarks/results/<gpu>/.
set -u -o pipefail
T0=$(date +%s)
: "${OUT:=device_out}" "${LIMIT:=400}" "${ENV_ARGS:=--num-envs 4096 8192 --resolutions 224 --physics planar --no-peers --steps 10 --repeats 2}" \
  "${TRAIN_ARGS:=--num-envs 2048 --compute-dtype float32 bfloat16 --cnn-impl space_to_depth --chunks 2}" \
  "${KERNEL_ARGS:=skip}"
mkdir -p "$OUT/results"
source "$(dirname "$0")/common.sh"
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
left() { echo $((LIMIT - 20 - $(date +%s) + T0)); }
share=2; [ "$TRAIN_ARGS" = skip ] && share=1
# shellcheck disable=SC2086  # the *_ARGS are word lists
[ "$KERNEL_ARGS" = skip ] || timeout "$(( $(left) / 3 ))" python3 -u benchmarks/ray_kernel_throughput.py $KERNEL_ARGS --out-dir "$OUT/results" 2>&1 | stamp | tee -a "$OUT/log.txt"
# shellcheck disable=SC2086  # the *_ARGS are word lists
[ "$ENV_ARGS" = skip ] || timeout "$(( $(left) / share ))" python3 -u benchmarks/env_throughput.py $ENV_ARGS --out-dir "$OUT/results" 2>&1 | stamp | tee -a "$OUT/log.txt"
# shellcheck disable=SC2086
[ "$TRAIN_ARGS" = skip ] || timeout "$(left)" python3 -u benchmarks/train_throughput.py $TRAIN_ARGS --out "$OUT/results/train_throughput" 2>&1 | stamp | tee -a "$OUT/log.txt"
ls -la "$OUT/results"
echo "total $(( $(date +%s) - T0 )) s"
