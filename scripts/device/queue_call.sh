#!/usr/bin/env bash
# One device command for the measurements that benchmarks/README.md ("Still to measure") queues,
# in order, so that a session that gets a single machine start spends it on every one that fits.
# A stage runs only if its minimum fits what is left of LIMIT, gets at most its own limit, and
# comes back as $OUT/<stage>.tgz (its results and stamped log; a reproduction's compilation
# cache is dropped, so that all stages stay inside the 8 files that may come back).
# STAGES (default "mb4096 rgbd2") picks and orders them. Still open:
#   mb4096       the kitchen's referencing, seed 1, one RGB-D CNN at 4096 envs with 16 minibatches
#                (4x the gradient steps of rgbd4096 for the same data; #5)
#   rgbd2        the kitchen's baseline and referencing, seed 2, one RGB-D CNN: the two runs
#                batched in one program through the Pallas kernel, the GPU default (#5)
#   peers        the env at 4096 envs, 64x64, through the default kernel, beside its peers
#                (vmapped mjx.ray, the classic CPU MuJoCo loop; #4)
#   trainscale   training through the default kernel at 4096 envs, separate CNNs (the
#                original's structure) against one RGB-D CNN (#5)
#   trainversions  training env steps/s on the version-1 scenes (results/v1/scenes_mjcf) beside
#                version 2's (scenes_mjcf), 1024 envs, the GPU default configuration (#45)
#   physics      the env at 4096 envs, 64x64, through the default kernel: MJX physics (contacts
#                by true distance, sim.mjx_contacts) beside planar, one run (#49)
#   humans       the env at 4096 envs, 64x64, the kitchen, with the articulated human beside the
#                rigid figure, through the default kernel: its cost against the 15% budget (#49)
# Measured (benchmarks/README.md; kernel224 on an H100), kept to repeat on another card:
#   kernel224    the env at 224x224, 4096 envs: the culled XLA caster against the kernel (#4)
#   kernel       the Pallas ray kernel against the XLA caster's keys at 16384 envs, 64x64
#                (tiles 32 and 16), then the env through both kernels at 16384 and 4096 envs (#4)
#   rgbd         the kitchen's baseline and referencing, seed 1, one RGB-D CNN (#5)
#   rgbd4096     the kitchen's referencing, seed 1, one RGB-D CNN at 4096 envs (#5)
#   trainkernel  training at 4096 envs with one RGB-D CNN through both ray kernels (#4, #5)
#   breakdown    where an env step goes at 4096 and 16384 envs, 64x64 (#4)
# A reproduction stage cut off by its limit can be sent again on the warm machine: it resumes
# its runs, or evaluates the finished ones. Needs .whl/site.tgz (make_site_bundle.sh).
# Example, one 10-minute command:
#   LIMIT=580 STAGES="mb4096 rgbd2" bash scripts/device/queue_call.sh
# Afterwards, here: unpack each $OUT/<stage>.tgz, then follow benchmark_call.sh's or
# reproduce_call.sh's own note (the stage's folder is that script's $OUT).
set -u -o pipefail
T0=$(date +%s)
: "${OUT:=device_out}" "${LIMIT:=580}" "${STAGES:=mb4096 rgbd2}"
here=$(dirname "$0")
mkdir -p "$OUT"
left() { echo $((LIMIT - 10 - $(date +%s) + T0)); }

# run_stage NAME MIN_S MAX_S VAR=VALUE... SCRIPT: the script with those variables, OUT=$OUT/NAME
# and LIMIT=min(MAX_S, what is left); skipped when less than MIN_S is left.
run_stage() {
  local name=$1 min_s=$2 max_s=$3; shift 3
  local limit; limit=$(left)
  [ "$limit" -gt "$max_s" ] && limit=$max_s
  if [ "$limit" -lt "$min_s" ]; then
    echo "[$(( $(date +%s) - T0 ))s] skip $name: $limit s left, it needs $min_s" | tee -a "$OUT/queue.txt"
    return
  fi
  echo "[$(( $(date +%s) - T0 ))s] $name: limit $limit s" | tee -a "$OUT/queue.txt"
  env OUT="$OUT/$name" LIMIT="$limit" "$@"
  rm -f "$OUT/$name"/jaxcache.tar.*
  tar czf "$OUT/$name.tgz" -C "$OUT" "$name" && rm -rf "${OUT:?}/$name"
  echo "[$(( $(date +%s) - T0 ))s] $name done" | tee -a "$OUT/queue.txt"
}

# own_dirs NAME: runs_dev and res_dev as stage NAME left them, so that NAME run again on a warm
# machine resumes its runs and evaluates finished ones; emptied when anything else wrote them
# (the reproduction skips a run whose result it finds, and num_envs is not part of a result's setup).
own_dirs() {
  [ "$(cat runs_dev/.stage 2>/dev/null)" = "$1" ] || rm -rf runs_dev res_dev
  mkdir -p runs_dev && echo "$1" > runs_dev/.stage
}

known=" mb4096 rgbd2 kernel224 peers trainscale trainversions physics humans kernel rgbd rgbd4096 trainkernel breakdown "
for stage in $STAGES; do   # a misspelt stage stops the command before anything runs
  [[ $known == *" $stage "* ]] || { echo "unknown stage '$stage' (one of:$known)" >&2; exit 2; }
done
for stage in $STAGES; do
  case $stage in
    rgbd4096|mb4096)   # the same run; mb4096 with 4x the minibatches
      own_dirs "$stage"
      minibatches=""; [ "$stage" = mb4096 ] && minibatches="--num-minibatches 16"
      run_stage "$stage" 240 330 ROOM=kitchen METHODS=referencing SEEDS=1 EXPORT=0 \
        EXTRA="--eval-batch-size 1024 -- --image-encoder rgbd --num-envs 4096 $minibatches" \
        bash "$here/reproduce_call.sh" ;;
    rgbd|rgbd2)        # seed 1, or seed 2
      own_dirs "$stage"
      seed=${stage#rgbd}
      run_stage "$stage" 300 420 ROOM=kitchen METHODS="baseline referencing" SEEDS="${seed:-1}" EXPORT=0 \
        EXTRA="-- --image-encoder rgbd" bash "$here/reproduce_call.sh" ;;
    kernel224)
      run_stage kernel224 120 200 TRAIN_ARGS=skip \
        ENV_ARGS="--num-envs 4096 --resolutions 224 --physics planar --ray-kernels xla pallas --cull-fractions 0.35 --no-peers --steps 10 --repeats 2" \
        bash "$here/benchmark_call.sh" ;;
    peers)
      run_stage peers 200 330 TRAIN_ARGS=skip \
        ENV_ARGS="--num-envs 4096 --resolutions 64 --physics planar --peer-envs 1024 --peer-resolutions 64 --steps 20 --repeats 2" \
        bash "$here/benchmark_call.sh" ;;
    trainscale)
      run_stage trainscale 250 400 ENV_ARGS=skip \
        TRAIN_ARGS="--num-envs 4096 --cnn-impl space_to_depth --image-encoder separate rgbd --chunks 2" \
        bash "$here/benchmark_call.sh" ;;
    trainversions)
      run_stage trainversions 200 330 ENV_ARGS=skip \
        TRAIN_ARGS="--num-envs 1024 --scenes-dirs results/v1/scenes_mjcf scenes_mjcf --chunks 2" \
        bash "$here/benchmark_call.sh" ;;
    physics)
      run_stage physics 150 250 TRAIN_ARGS=skip \
        ENV_ARGS="--num-envs 4096 --resolutions 64 --physics planar mjx --no-peers --steps 20 --repeats 2" \
        bash "$here/benchmark_call.sh" ;;
    humans)
      run_stage humans 120 200 TRAIN_ARGS=skip \
        ENV_ARGS="--num-envs 4096 --resolutions 64 --room-type kitchen --physics planar --humans rigid articulated --no-peers --steps 20 --repeats 2" \
        bash "$here/benchmark_call.sh" ;;
    kernel)
      run_stage kernel 130 230 TRAIN_ARGS=skip \
        KERNEL_ARGS="--num-envs 16384 --resolutions 64 --tiles 32 16 --warps 4 --cull-tiles 1 --repeats 3" \
        ENV_ARGS="--num-envs 16384 4096 --resolutions 64 --physics planar --ray-kernels xla pallas --no-peers --steps 20 --repeats 2" \
        bash "$here/benchmark_call.sh" ;;
    trainkernel)
      run_stage trainkernel 300 400 ENV_ARGS=skip \
        TRAIN_ARGS="--num-envs 4096 --cnn-impl space_to_depth --image-encoder rgbd --ray-kernel xla pallas --chunks 2" \
        bash "$here/benchmark_call.sh" ;;
    breakdown)
      run_stage breakdown 200 330 TRAIN_ARGS=skip \
        ENV_ARGS="--num-envs 4096 16384 --resolutions 64 --physics planar --cull-fractions 0 --breakdown --no-peers" \
        bash "$here/benchmark_call.sh" ;;
  esac
done
ls -la "$OUT"
echo "total $(( $(date +%s) - T0 )) s"
