#!/usr/bin/env bash
# Long fuzz run of every service entry point (tests/fuzz.rs): CASES cases (default 100 000)
# against the library, the generalizer and an agent in one process; prints the outcome of every
# case kind and the number of panics (must be 0), and fails on the first case whose answer is
# missing, late (10 s), undecodable, untyped or INTERNAL.
#
#   scripts/fuzz.sh [CASES] [SEED] [ENTRIES]   (ENTRIES e.g. Store,DemoPut,Delete,Config,QueryGet,QueryPut)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}"
export DMPLAB_FUZZ_CASES="${1:-100000}"
export DMPLAB_FUZZ_SEED="${2:-20100503}"
export DMPLAB_FUZZ_ENTRIES="${3:-}"
export RUST_LOG="${RUST_LOG:-error}"
# --workspace: the same feature resolution as `cargo test --workspace`, so nothing is rebuilt.
time cargo test --workspace --locked --test fuzz -- --nocapture
