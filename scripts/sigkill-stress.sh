#!/usr/bin/env bash
# Runs the SIGKILL crash test of tests/services.rs RUNS times (default 20): each run starts
# `dmplab library` as a child process, keeps at least eight multi-example stores pending, kills
# it with SIGKILL on the fourth acknowledgement, restarts it on the same database and checks
# that every acknowledged batch is there and no batch is there in part. Prints one line per run
# and the totals: kills, batches acknowledged, stores pending at the kill (acknowledged after it,
# stored without acknowledgement, not stored), acknowledged examples lost (must be 0).
#
#   scripts/sigkill-stress.sh [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}"
runs=${1:-20}
test=sigkill_with_stores_in_flight_keeps_acknowledged_batches_and_no_batch_in_part
cargo test --locked --test services --no-run --quiet
kills=0 acked=0 pending=0 late=0 unacked=0 lost=0 failed=0
for i in $(seq 1 "$runs"); do
  if out=$(cargo test --locked --quiet --test services "$test" -- --exact --nocapture 2>&1); then
    status=ok
  else
    status=FAILED; failed=$((failed + 1))
  fi
  line=$(grep '^sigkill:' <<<"$out" || true)
  echo "run $i ($status): ${line:-no sigkill line}"
  [[ "$status" == ok ]] || grep -E 'panicked|assert' <<<"$out" | head -5
  if [[ -n "$line" ]]; then
    read -r k a p l8 u lo < <(sed -E 's/^sigkill: ([0-9]+) kill, ([0-9]+) batches acknowledged \([0-9]+ examples\), ([0-9]+) pending at the kill: ([0-9]+) acknowledged after it, ([0-9]+) stored unacknowledged, [0-9]+ not stored; ([0-9]+) acknowledged examples lost$/\1 \2 \3 \4 \5 \6/' <<<"$line")
    kills=$((kills + k)) acked=$((acked + a)) pending=$((pending + p)) late=$((late + l8)) unacked=$((unacked + u)) lost=$((lost + lo))
  fi
done
echo "sigkill stress: $runs runs, $failed failed; $kills kills, $acked batches acknowledged ($((acked * 3)) examples), $pending stores pending at the kills ($late acknowledged after the kill, $unacked stored without acknowledgement, $((pending - late - unacked)) not stored), $lost acknowledged examples lost"
[[ $failed -eq 0 && $lost -eq 0 ]]
