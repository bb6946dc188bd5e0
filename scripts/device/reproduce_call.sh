#!/usr/bin/env bash
# One device command of the paper reproduction: trains ROOM x METHODS x SEEDS together in one
# jit (scripts/reproduce_paper.py --method-batch 0 --seed-batch 0), evaluates them on the
# device, and packs what must come back into $OUT (at most 8 files of 16 MiB):
#   res.tgz          results (results.json, tables, episodes.npz) and each run's config/metrics
#   log.txt          the output, each line stamped with the seconds since the start
#   jaxcache.tar.*   the compilation cache, when this command added to it (carry it, unpacked
#                    as .jaxcache, into the next command: the same program then skips its compile)
#   exports.tar.*    float16 exports of this command's runs of its lowest seed, for
#                    python -m gesjax.analysis evidence here (about 15 MiB a run; EXPORT=0 skips
#                    them, and they are left out when they would not fit the 8 files / 64 MiB)
# Needs .whl/site.tgz (make_site_bundle.sh). Example, a 10-minute command:
#   LIMIT=585 ROOM=kitchen METHODS="baseline referencing" SEEDS=2 bash scripts/device/reproduce_call.sh
# Afterwards, here: unpack res.tgz, copy res_dev/* into results/ and meta/* into
# results/training_runs/, then python scripts/reproduce_paper.py --aggregate-only.
# `cat exports.tar.* | tar xf -` gives exports_dev/seed{S}/{room}/{method}, each a run dir for
# python -m gesjax.analysis evidence --run-dir ... --baseline-run-dir .../baseline.
set -u -o pipefail
T0=$(date +%s)
: "${OUT:=device_out}" "${LIMIT:=585}" "${ROOM:=kitchen}" "${METHODS:?}" "${SEEDS:?}" "${EXPORT:=1}"
mkdir -p "$OUT"
rm -rf exports_dev   # a warm machine keeps the last command's, which already came back
export_flag=""
if [ "$EXPORT" = 1 ]; then
  export_flag="--export-dir exports_dev/seed$(printf '%s\n' $SEEDS | sort -n | head -1)"
fi
source "$(dirname "$0")/common.sh"
export GESJAX_CACHE_DIR=$PWD/.jaxcache
mkdir -p "$GESJAX_CACHE_DIR"
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
cached_before=$(ls "$GESJAX_CACHE_DIR" | wc -l)
budget=$((LIMIT - 60 - $(date +%s) + T0))   # a minute for packing
echo "budget for training and evaluation: $budget s"
# shellcheck disable=SC2086  # METHODS and SEEDS are word lists
timeout "$budget" python3 -u scripts/reproduce_paper.py --rooms "$ROOM" --methods $METHODS --seeds $SEEDS \
  --method-batch 0 --seed-batch 0 --runs-dir runs_dev --results-dir res_dev $export_flag ${EXTRA:-} 2>&1 \
  | stamp | tee "$OUT/log.txt"
echo "training and evaluation ended at $(( $(date +%s) - T0 )) s"
rm -rf meta
for run in runs_dev/*/; do
  name=$(basename "$run"); mkdir -p "meta/$name"
  cp "$run"/config.json "$run"/metrics.jsonl "$run"/metrics.csv "meta/$name/" 2>/dev/null
done
tar czf "$OUT/res.tgz" res_dev meta
if [ "$(ls "$GESJAX_CACHE_DIR" | wc -l)" != "$cached_before" ]; then
  tar cf - .jaxcache | split -b 15m - "$OUT/jaxcache.tar."
fi
if [ -d exports_dev ]; then
  # what may come back: 8 files of 16 MiB, 64 MiB together; keep 4 MiB for the log and res.tgz
  export_mib=$(du -sm exports_dev | cut -f1)
  export_files=$(( (export_mib + 14) / 15 ))
  if [ $(( $(du -sm "$OUT" | cut -f1) + export_mib )) -le 60 ] && [ $(( $(ls "$OUT" | wc -l) + export_files )) -le 8 ]; then
    tar cf - exports_dev | split -b 15m - "$OUT/exports.tar."
  else
    echo "exports left out: $export_mib MiB would not fit beside the other files (8 files, 64 MiB)"
  fi
fi
ls -la "$OUT"
echo "total $(( $(date +%s) - T0 )) s"
