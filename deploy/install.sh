#!/usr/bin/env bash
# Installs dmplab on one lab machine (deploy/README.md, step 2), as root:
#
#   deploy/install.sh [path/to/dmplab]     (default: $CARGO_TARGET_DIR/release/dmplab)
#
# - /usr/local/bin/dmplab, and /usr/local/bin/zenohd 1.10.2 (built once with cargo install into
#   ~/.cache/dmplab-zenohd, reused afterwards);
# - a system user `dmplab`;
# - /etc/dmplab/ with router.json5, passwords and config/*.json5 from deploy/, unless already
#   there (never overwritten: copy your own versions over them), readable by root and dmplab only;
# - the systemd units of deploy/systemd/ in /etc/systemd/system (nothing is enabled).
# ROOT=/some/dir installs below that directory instead of / (for a dry run).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=${ROOT:-}
target=${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}
bin=${1:-$target/release/dmplab}
zenohd_root=$HOME/.cache/dmplab-zenohd

[ -x "$bin" ] || { echo "install: no dmplab binary at $bin (cargo build --release -p dmplab)" >&2; exit 1; }
if ! { [ -x "$zenohd_root/bin/zenohd" ] &&
  "$zenohd_root/bin/zenohd" --version 2>/dev/null | grep -q 'zenohd v1\.10\.2'; }; then
  cargo install zenohd --version 1.10.2 --locked --root "$zenohd_root"
fi
install -d "$root/usr/local/bin" "$root/etc/dmplab/config" "$root/etc/dmplab/tls" \
  "$root/etc/systemd/system"
install -m 755 "$bin" "$root/usr/local/bin/dmplab"
install -m 755 "$zenohd_root/bin/zenohd" "$root/usr/local/bin/zenohd"

if [ -z "$root" ] && ! id dmplab >/dev/null 2>&1; then
  useradd --system --no-create-home --shell /usr/sbin/nologin dmplab
fi
copy() { # copy SRC DEST: only if DEST is missing
  [ -e "$2" ] || install -m 640 "$1" "$2"
}
copy "$here/zenohd/router.json5" "$root/etc/dmplab/router.json5"
copy "$here/config/passwords" "$root/etc/dmplab/passwords"
for f in "$here"/config/*.json5; do copy "$f" "$root/etc/dmplab/config/$(basename "$f")"; done
[ -e "$root/etc/dmplab/router.env" ] ||
  echo "DMPLAB_ROUTER_PEERS=" >"$root/etc/dmplab/router.env"
if [ -z "$root" ]; then
  chown -R root:dmplab /etc/dmplab
  chmod 750 /etc/dmplab /etc/dmplab/config /etc/dmplab/tls
fi
install -m 644 "$here"/systemd/*.service "$root/etc/systemd/system/"
if [ -z "$root" ] && [ -d /run/systemd/system ]; then
  systemctl daemon-reload
fi
echo "installed; next: certificates (deploy/make-certs.sh), passwords (deploy/passwords.sh), router.env"
