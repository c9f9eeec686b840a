#!/usr/bin/env bash
# Side-by-side comparison of dmplab with its peers, in one command:
#
#   benches/compare/run.sh [--quick] [--out PATH] [--rounds N] [--idle-wait SECONDS]
#                          [--workloads fit,rollout,generalize,cartesian]
#
# 1. creates (once, then reuses) a Python venv in ~/.cache/dmplab-compare/venv and installs the
#    pinned peers from requirements.txt (movement-primitives + pytransform3d, pydmps, NumPy);
# 2. builds the dmplab side, `dmplab-compare`, in release;
# 3. runs compare.py: every workload through each peer and through dmplab, alternating, over
#    several rounds, with single-threaded BLAS; prints one table and writes
#    ~/.cache/dmplab-compare/results.json (and a copy at --out PATH).
#
# --quick is a fast self-check (2 rounds, few repetitions); its numbers are not the ones to
# quote. Not part of CI. Needs python3 (with venv), cargo, and access to PyPI on first run.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
cache="$HOME/.cache/dmplab-compare"
venv="$cache/venv"
python="${PYTHON:-python3}"

mkdir -p "$cache"

# --- 1. the venv, reused while requirements.txt and the Python version are unchanged --------
stamp="$venv/.dmplab-requirements"
want="$( (sha256sum "$here/requirements.txt" | cut -d' ' -f1; "$python" --version) | tr '\n' ' ')"
if [[ ! -x "$venv/bin/python" || ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
  echo "== setting up $venv (pinned peers from requirements.txt)"
  rm -rf "$venv"
  "$python" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"
  echo "$want" > "$stamp"
fi

# --- 2. the dmplab side ---------------------------------------------------------------------
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}"
echo "== cargo build --release -p dmplab-compare"
(cd "$root" && cargo build --release --quiet -p dmplab-compare)
bin="$CARGO_TARGET_DIR/release/dmplab-compare"

# --- 3. the comparison, single-threaded BLAS ------------------------------------------------
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
# Matplotlib (a dependency of movement-primitives) must not need a display or write to $HOME.
export MPLBACKEND=Agg MPLCONFIGDIR="$cache/matplotlib"
cd "$here"
exec "$venv/bin/python" compare.py --bin "$bin" "$@"
