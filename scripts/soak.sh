#!/usr/bin/env bash
# Soak test: `dmplab up` (or, with --split, `dmplab library`, `dmplab generalizer` and
# `dmplab agent --robot hoap` as separate processes) on a fresh data directory and a port of its
# own, loaded for DURATION seconds by crates/client/examples/soak.rs: several clients mixing
# queries (valid and invalid, by get and by put), stores, deletes, policies to the HOAP-3 agent
# and target updates. Prints p50/p99 latency and each process's VmRSS per 10 s window; fails on
# a lost, duplicated or wrong reply or on more than 5 % memory growth after the warm-up.
#
#   scripts/soak.sh [DURATION_S] [--split] [SOAK_ARGS...]   (default 600 s; CI runs 60 s)
#
# SOAK_ARGS go to the soak client, e.g. `--warmup 0.5` (see `--help` of the example).
# SOAK_KEEP_LOGS=DIR keeps the services' logs there. DMPLAB_BIN and SOAK_BIN use binaries
# built elsewhere (CI builds both in one cargo invocation) instead of building them here.
set -euo pipefail
cd "$(dirname "$0")/.."
duration=${1:-600}
shift || true
split=
if [[ "${1:-}" == "--split" ]]; then
  split=--split
  shift
fi
port=${SOAK_PORT:-17461}
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}"
# One cargo invocation for the binary and the example, so both resolve their dependencies'
# features alike and the graph is compiled once (built apart, the example needs a second copy of
# most of it, zenoh among it). CI builds the same way and passes both binaries in.
if [[ -z "${DMPLAB_BIN:-}" || -z "${SOAK_BIN:-}" ]]; then
  cargo build --release --locked --quiet -p dmplab -p dmplab-client --bin dmplab --example soak
fi
bin="${DMPLAB_BIN:-$CARGO_TARGET_DIR/release/dmplab}"
soak="${SOAK_BIN:-$CARGO_TARGET_DIR/release/examples/soak}"
data=$(mktemp -d)
logs=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  if [[ -n "${SOAK_KEEP_LOGS:-}" ]]; then cp -r "$logs/." "$SOAK_KEEP_LOGS/"; fi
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
"$soak" -e "$ep" --duration "$duration" "${pid_args[@]}" "$@"
