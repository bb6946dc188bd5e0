#!/usr/bin/env bash
# One device command of benchmarks/time_to_quality.py: seconds from the start of
# `python -m gesjax.train` until validation SR@1 reaches 35% and 40% (the kitchen, referencing),
# for each of CONFIGS (its built-in names, or 'name: --flag value ...' entries, one per line of
# CONFIGS), one after another within LIMIT, each given an equal share of what is left (at most
# MAX_S). Results (JSON + markdown naming the GPU, the SR@1-against-seconds plot) and a stamped
# log go to $OUT. Needs .whl/site.tgz (make_site_bundle.sh). Example, one 10-minute command:
#   LIMIT=590 CONFIGS="e1024_t128 e4096_t32" ARGS="--fresh-cache --warm-start" bash scripts/device/time_to_quality_call.sh
# A cold configuration needs about 200 s on an H100 before its first evaluation: give each 280 s.
# ARGS goes to time_to_quality.py (e.g. ARGS="--fresh-cache --warm-start": cold compiles, and each
# configuration's command run again to its first chunk on the cache it filled; or ARGS="--seed 2",
# which goes on to every training). Afterwards, here: copy
# $OUT/results/time_to_quality.* into benchmarks/results/<gpu>/ under a name saying what was swept.
set -u -o pipefail
T0=$(date +%s)
: "${OUT:=device_out}" "${LIMIT:=590}" "${CONFIGS:=e1024_t128 e4096_t32}" "${MAX_S:=300}" \
  "${ARGS:=}"
mkdir -p "$OUT/results"
source "$(dirname "$0")/common.sh"
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
# one configuration a line when any holds a ':' (its flags have spaces), else one a word
if [[ $CONFIGS == *:* ]]; then mapfile -t configs < <(grep -v '^[[:space:]]*$' <<< "$CONFIGS")
else read -r -a configs <<< "$CONFIGS"; fi
rm -rf /tmp/time_to_quality   # a warm machine keeps the last command's runs
budget=$((LIMIT - 30 - $(date +%s) + T0))   # 30 s for stopping the last training and packing
stopping=15   # seconds a configuration for stopping its training
[[ $ARGS == *--warm-start* ]] && stopping=60   # and for its second, warm-cache command to its first chunk
share=$(( budget / ${#configs[@]} - stopping ))
[ "$share" -gt "$MAX_S" ] && share=$MAX_S
echo "${#configs[@]} configuration(s), at most $share s each"
# shellcheck disable=SC2086  # ARGS is a word list
timeout "$budget" python3 -u benchmarks/time_to_quality.py --configs "${configs[@]}" --max-seconds "$share" \
  --work-dir /tmp/time_to_quality --out "$OUT/results/time_to_quality" $ARGS 2>&1 | stamp | tee "$OUT/log.txt"
for f in /tmp/time_to_quality/*.log; do   # each training's own output, its last lines
  [ -f "$f" ] && { echo "== $f"; tail -n 40 "$f"; } >> "$OUT/trainings.txt"
done
ls -la "$OUT/results"
echo "total $(( $(date +%s) - T0 )) s"
