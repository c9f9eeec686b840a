#!/usr/bin/env bash
# Installs dmplab on one lab machine (deploy/README.md, step 4), as root, with only what the
# machine's roles need:
#
#   deploy/install.sh --roles ROLE[,ROLE...] [--secrets DIR] [--tls DIR] [--connect ENDPOINT]...
#                     [--prune] [path/to/dmplab]        (default: $CARGO_TARGET_DIR/release/dmplab)
#
# ROLE is router, library, generalizer, coach, importer, client, operator or agent-<robot id>. Each role gets a
# system user and group of its own, named dmplab-<role>, and its secrets are readable by that
# group only (root:dmplab-<role>, 0640; add a person to dmplab-client, dmplab-operator or
# dmplab-importer to let them use that role):
#   router       /etc/dmplab/router.json5 (the router's own password), /etc/dmplab/passwords (every
#                role's password: the usrpwd dictionary), /etc/dmplab/tls/ (ca.crt, the listen and
#                connect certificates and their keys); /etc/dmplab/router.env (no secret, 0644);
#                /usr/local/bin/zenohd 1.10.2 (built once with cargo install into
#                ~/.cache/dmplab-zenohd); the unit dmplab-router.service;
#   <role>       /etc/dmplab/config/<role>.json5 (its user and password); /usr/local/bin/dmplab;
#                the unit of its service (dmplab-library.service with /var/lib/dmplab owned by
#                dmplab-library, dmplab-generalizer@.service, dmplab-coach.service,
#                dmplab-agent@.service; importer,
#                client and operator are run by people and have none).
# --secrets DIR  where the passwords come from: a directory made by deploy/passwords.sh (it
#                needs only the files of this machine's roles). Without it the samples of deploy/
#                are installed, and only where nothing is installed yet.
# --tls DIR      the router's certificates: DIR/{ca.crt,listen.crt,listen.key,connect.crt,
#                connect.key} as written by deploy/make-certs.sh for this machine.
# --connect E    the router the role configs connect to, instead of this machine's own
#                (tcp/127.0.0.1:7447); repeat it to list fallbacks. For a machine without a
#                router role, e.g. a robot PC: --connect tcp/192.0.2.12:7447.
# --prune        removes what none of ROLES needs (left by an earlier installation, e.g. other
#                roles' secrets, the router's files, units); without it they are listed as warnings.
# Files given by --secrets and --tls replace the installed ones; the owners and modes above are
# set again on every run. ROOT=DIR installs below DIR instead of / and points the router config
# at DIR/etc/dmplab (deploy/lab/run.sh runs each of its hosts from such a tree); the users are
# still created on this machine when run as root. DMPLAB_USER_PREFIX (default dmplab-) names
# the users (the lab uses its own, the units expect the default).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=${ROOT:-}
prefix=${DMPLAB_USER_PREFIX:-dmplab-}
target=${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}
zenohd_root=$HOME/.cache/dmplab-zenohd
# The transports the router config (deploy/zenohd/router.json5) uses, and nothing else: TCP and
# TLS links and usrpwd authentication (access control is in zenoh's core). Without QUIC,
# WebSocket, UDP, Unix sockets, compression and public-key auth the router has less to attack
# and fewer crates to build (no quinn, tungstenite, rsa, lz4). For those, build zenohd with its
# defaults.
zenohd_features=zenoh/transport_tcp,zenoh/transport_tls,zenoh/auth_usrpwd

say() { echo "install: $*"; }
die() {
  echo "install: $*" >&2
  exit 1
}
usage() {
  sed -n '2,35p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

roles_arg="" secrets="" tls="" bin="" prune=0
connect=()
while [ $# -gt 0 ]; do
  case $1 in
    --roles) roles_arg=${2:?--roles needs a value}; shift 2 ;;
    --secrets) secrets=${2:?--secrets needs a directory}; shift 2 ;;
    --tls) tls=${2:?--tls needs a directory}; shift 2 ;;
    --connect) connect+=("${2:?--connect needs an endpoint}"); shift 2 ;;
    --prune) prune=1; shift ;;
    -h | --help) usage ;;
    -*) echo "install: unknown option $1" >&2; usage ;;
    *) [ -z "$bin" ] || usage; bin=$1; shift ;;
  esac
done
[ -n "$roles_arg" ] || { echo "install: --roles is required" >&2; usage; }
IFS=, read -r -a roles <<<"$roles_arg"
router=0 services=()
for role in "${roles[@]}"; do
  case $role in
    router) router=1 ;;
    library | generalizer | importer | client | operator | coach) services+=("$role") ;;
    agent-*)
      [[ $role =~ ^agent-[a-z0-9][a-z0-9_-]*$ ]] || die "bad robot id in $role"
      services+=("$role")
      ;;
    *) die "unknown role $role (router, library, generalizer, importer, client, operator, coach, agent-<id>)" ;;
  esac
done
bin=${bin:-$target/release/dmplab}

if [ "$(id -u)" -eq 0 ]; then
  owners=1
else
  [ -n "$root" ] || die "run as root (or with ROOT=DIR for a dry run)"
  owners=0
  say "not root: modes are set, owners and users are not"
fi
if [ ${#services[@]} -gt 0 ]; then
  [ -x "$bin" ] || die "no dmplab binary at $bin (cargo build --release -p dmplab)"
fi
[ -z "$tls" ] || [ $router -eq 1 ] || die "--tls is for the router role"
if [ -n "$secrets" ]; then
  [ -d "$secrets" ] || die "no secrets directory $secrets (deploy/passwords.sh makes one)"
fi

etc=$root/etc/dmplab
user() { echo "$prefix$1"; }
# own OWNER:GROUP MODE PATH...: the owner only as root (a dry run keeps the caller's).
own() {
  local who=$1 mode=$2
  shift 2
  chmod "$mode" "$@"
  [ $owners -eq 0 ] || chown "$who" "$@"
}
# put SRC DEST GROUP MODE: installs SRC as DEST, readable by root:GROUP with MODE.
put() {
  install -m 600 "$1" "$2"
  own "root:$3" "$4" "$2"
}
# secret NAME DEST GROUP: DEST from the secrets directory, else (if DEST is missing) the sample.
secret() {
  local name=$1 dest=$2 group=$3 sample
  case $name in
    passwords) sample=$here/config/passwords ;;
    router.json5) sample=$here/zenohd/router.json5 ;;
    config/*) sample=$here/$name ;;
  esac
  if [ -n "$secrets" ]; then
    [ -f "$secrets/$name" ] || die "no $name in $secrets"
    put "$secrets/$name" "$dest" "$group" 640
  elif [ -e "$dest" ]; then
    own "root:$group" 640 "$dest"
  elif [ -f "$sample" ]; then
    put "$sample" "$dest" "$group" 640
    say "$dest: sample passwords (lab-*-change-me); replace them (deploy/passwords.sh)"
  else
    die "no $name: give --secrets DIR with it (deploy/README.md, another robot)"
  fi
}

# --- users: one per role ------------------------------------------------------------------------
for role in "${roles[@]}"; do
  name=$(user "$role")
  if [ $owners -eq 1 ] && ! id "$name" >/dev/null 2>&1; then
    useradd --system --user-group --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin "$name"
    say "user $name"
  fi
done

# --- files ----------------------------------------------------------------------------------------
install -d -m 755 "$root/usr/local/bin" "$root/etc/systemd/system" "$etc"
own root:root 755 "$etc"
units=()
if [ $router -eq 1 ]; then
  if ! { [ -x "$zenohd_root/bin/zenohd" ] &&
    "$zenohd_root/bin/zenohd" --version 2>/dev/null | grep -q 'zenohd v1\.10\.2'; }; then
    cargo install zenohd --version 1.10.2 --locked --root "$zenohd_root" \
    --no-default-features --features "$zenohd_features"
  fi
  install -m 755 "$zenohd_root/bin/zenohd" "$root/usr/local/bin/zenohd"
  group=$(user router)
  secret router.json5 "$etc/router.json5" "$group"
  [ -z "$root" ] || sed -i "s#\"/etc/dmplab/#\"$etc/#g" "$etc/router.json5"
  secret passwords "$etc/passwords" "$group"
  install -d "$etc/tls"
  own "root:$group" 750 "$etc/tls"
  for f in ca.crt listen.crt connect.crt listen.key connect.key; do
    mode=644
    [[ $f != *.key ]] || mode=640
    if [ -n "$tls" ]; then
      [ -f "$tls/$f" ] || die "no $f in $tls (deploy/make-certs.sh)"
      put "$tls/$f" "$etc/tls/$f" "$group" $mode
    elif [ -e "$etc/tls/$f" ]; then
      own "root:$group" $mode "$etc/tls/$f"
    else
      say "no $etc/tls/$f yet: install the certificates with --tls (deploy/make-certs.sh)"
    fi
  done
  if [ ! -e "$etc/router.env" ]; then
    cat >"$etc/router.env" <<'ENV'
# The routers this one connects to (deploy/README.md), e.g.
#   DMPLAB_ROUTER_PEERS=-e tls/192.0.2.12:7448 -e tls/192.0.2.13:7448
DMPLAB_ROUTER_PEERS=
# Empty: router.json5's listeners. A router that robot PCs connect to lists all of them, with its
# own address for the robots: -l replaces router.json5's listeners.
#   DMPLAB_ROUTER_LISTEN=-l tcp/127.0.0.1:7447 -l tls/0.0.0.0:7448 -l tcp/192.0.2.12:7447
DMPLAB_ROUTER_LISTEN=
ENV
  fi
  own root:root 644 "$etc/router.env"
  units+=(dmplab-router.service)
fi
if [ ${#services[@]} -gt 0 ]; then
  install -m 755 "$bin" "$root/usr/local/bin/dmplab"
  install -d "$etc/config"
  own root:root 755 "$etc/config"
fi
endpoints=""
for e in "${connect[@]}"; do endpoints="$endpoints${endpoints:+, }\"$e\""; done
for role in "${services[@]}"; do
  group=$(user "$role")
  secret "config/$role.json5" "$etc/config/$role.json5" "$group"
  if [ -n "$endpoints" ]; then
    sed -i "s#^\(\s*connect: { endpoints: \)\[[^]]*\]#\1[$endpoints]#" "$etc/config/$role.json5"
    grep -qF "[$endpoints]" "$etc/config/$role.json5" ||
      die "$etc/config/$role.json5: no 'connect: { endpoints: [...] }' line to set"
  fi
  case $role in
    library)
      install -d "$root/var/lib/dmplab"
      own "$group:$group" 750 "$root/var/lib/dmplab"
      units+=(dmplab-library.service)
      ;;
    generalizer) units+=(dmplab-generalizer@.service) ;;
    coach) units+=(dmplab-coach.service) ;;
    agent-*) units+=(dmplab-agent@.service) ;;
  esac
done
for unit in $(printf '%s\n' "${units[@]}" | sort -u); do
  sed "s/^\(User\|Group\)=dmplab-/\1=$prefix/" "$here/systemd/$unit" \
    >"$root/etc/systemd/system/$unit"
  chmod 644 "$root/etc/systemd/system/$unit"
done

# --- what other roles left, e.g. an earlier installation that put everything everywhere -----------
wanted=" ${services[*]} "
stale=()
if [ $router -eq 0 ]; then
  for f in "$etc/router.json5" "$etc/passwords" "$etc/tls" "$etc/router.env"; do
    [ ! -e "$f" ] || stale+=("$f")
  done
fi
for f in "$etc"/config/*.json5; do
  [ -e "$f" ] || continue
  role=$(basename "$f" .json5)
  [[ $wanted == *" $role "* ]] || stale+=("$f")
done
for f in "$root"/etc/systemd/system/dmplab-*.service; do
  [ -e "$f" ] || continue
  [[ " ${units[*]} " == *" $(basename "$f") "* ]] || stale+=("$f")
done
for f in "${stale[@]}"; do
  if [ $prune -eq 1 ]; then
    rm -rf "$f"
    say "removed $f (no role of this machine needs it)"
  else
    say "WARNING: $f is not for this machine's roles; remove it (or run with --prune)"
  fi
done

if [ -z "$root" ] && [ -d /run/systemd/system ]; then
  systemctl daemon-reload
fi
say "installed roles ${roles[*]} in ${root:-/}${units[*]:+ (units: $(printf '%s\n' "${units[@]}" | sort -u | paste -sd ' '))}"
