#!/usr/bin/env bash
# One device command of the shuffle, probe, embedding and persona evidence
# (python -m gesjax.analysis evidence) for the runs a reproduction command left in runs_dev/ on
# this warm machine: every gesture run beside the baseline of its room and seed, on the test
# episodes. Send it right after reproduce_call.sh, before the machine goes back (30 s idle):
# a fresh machine has no runs_dev/. Packs $OUT/evidence.tgz (evidence_dev/<run name>/, small)
# and log.txt. Example:
#   LIMIT=400 EPISODES=50 bash scripts/device/evidence_call.sh
# Afterwards, here: unpack evidence.tgz and copy evidence_dev/* into results/evidence/.
set -u -o pipefail
T0=$(date +%s)
: "${OUT:=device_out}" "${LIMIT:=400}" "${EPISODES:=50}"
mkdir -p "$OUT" evidence_dev
source "$(dirname "$0")/common.sh"
export GESJAX_CACHE_DIR=$PWD/.jaxcache
left() { echo $((LIMIT - 20 - $(date +%s) + T0)); }
shopt -s nullglob
for baseline in runs_dev/*__baseline__*/; do
  baseline=${baseline%/}
  name=$(basename "$baseline"); room=${name%%__*}; seed=${name##*__}
  for run in runs_dev/"$room"__*__"$seed"/; do
    run=${run%/}; agent=$(basename "$run")
    [ "$run" = "$baseline" ] && continue
    [ -d "evidence_dev/$agent" ] && continue   # done by an earlier command on this machine
    if [ "$(left)" -lt 60 ]; then echo "skip $agent: $(left) s left" | tee -a "$OUT/log.txt"; continue; fi
    echo "evidence of $agent beside $name" | stamp | tee -a "$OUT/log.txt"
    timeout "$(left)" python3 -u -m gesjax.analysis evidence --run-dir "$run" --baseline-run-dir "$baseline" \
      --split test --episodes-per-scene "$EPISODES" --out "evidence_dev/$agent.part" 2>&1 | stamp | tee -a "$OUT/log.txt" \
      && mv "evidence_dev/$agent.part" "evidence_dev/$agent"
  done
done
rm -rf evidence_dev/*.part
tar czf "$OUT/evidence.tgz" evidence_dev
ls -la "$OUT"
echo "total $(( $(date +%s) - T0 )) s"
