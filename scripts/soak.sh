#!/usr/bin/env bash
# Soak test: `dmplab up` (or, with --split, `dmplab library`, `dmplab generalizer` and
# `dmplab agent --robot hoap` as separate processes) on a fresh data directory and a port of its
# own, loaded for DURATION seconds by crates/client/examples/soak.rs: several clients mixing
# queries (valid and invalid, by get and by put), stores, deletes, policies to the HOAP-3 agent
# and target updates. Prints p50/p99 latency and each process's VmRSS per 10 s window; fails on
# a lost, duplicated or wrong reply or on more than 5 % memory growth after the warm-up.
#
#   scripts/soak.sh [DURATION_S] [--split]     (default 600 s; 60 s is the size meant for CI)
set -euo pipefail
cd "$(dirname "$0")/.."
duration=${1:-600}
split=${2:-}
port=${SOAK_PORT:-17461}
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}"
cargo build --release --locked --quiet --bin dmplab
cargo build --release --locked --quiet -p dmplab-client --example soak
bin="$CARGO_TARGET_DIR/release/dmplab"
data=$(mktemp -d)
logs=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$data" "$logs"
}
trap cleanup EXIT
ep="tcp/127.0.0.1:$port"
wait_for() { # LOG PATTERN: the line a service prints when it serves
  for _ in $(seq 1 600); do
    grep -q "$2" "$1" 2>/dev/null && return 0
    sleep 0.5
  done
  echo "soak: '$2' never appeared in $1" >&2; cat "$1" >&2; return 1
}
pid_args=()
if [[ "$split" == "--split" ]]; then
  "$bin" library --data "$data" -l "$ep" --no-multicast-scouting --instance soak-library 2>"$logs/library" &
  pids+=($!); pid_args+=(--pid "library=$!")
  wait_for "$logs/library" "library serving"
  "$bin" generalizer -e "$ep" -l "tcp/127.0.0.1:$((port + 1))" --no-multicast-scouting --instance soak-generalizer 2>"$logs/generalizer" &
  pids+=($!); pid_args+=(--pid "generalizer=$!")
  "$bin" agent --robot hoap -e "$ep" -l "tcp/127.0.0.1:$((port + 2))" --no-multicast-scouting 2>"$logs/agent" &
  pids+=($!); pid_args+=(--pid "agent=$!")
  wait_for "$logs/generalizer" "generalizer serving"
  wait_for "$logs/agent" "listening on"
  "$bin" seed -e "$ep" --no-multicast-scouting >/dev/null
else
  "$bin" up --data "$data" -l "$ep" 2>"$logs/up" >/dev/null &
  pids+=($!); pid_args+=(--pid "up=$!")
  wait_for "$logs/up" "serving"
fi
"$CARGO_TARGET_DIR/release/examples/soak" -e "$ep" --duration "$duration" "${pid_args[@]}"
