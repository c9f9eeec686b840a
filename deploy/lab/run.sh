#!/usr/bin/env bash
# The namespaced lab: four "machines" as network namespaces on a bridge (10.77.0.0/24, inside
# the namespaces only), installed by deploy/install.sh as a lab admin would (one system user per
# role, each machine with only the secrets of its roles), with real zenohd 1.10.2 routers
# (mutual TLS between routers, user/password authentication, the default-deny ACL), and the
# dmplab services spread over them as in a real lab, each running as its role's user:
#
#   host A 10.77.0.11  router, library, importer (seeding and imports), the coach
#   host B 10.77.0.12  router (also the robot PC's), two generalizer replicas
#   host C 10.77.0.13  the robot PC: agents arm, hoap and humanoid; no router (they use B's)
#   host D 10.77.0.14  router, a client and an operator: dmplab tour (robots, as the operator),
#                      queries and benchmarks (as the client)
#
# Then it checks, printing PASS or FAIL for each: the robot PC holds only its agents' secrets
# and every secret is readable by its own role's user only; every robot completes its queries
# through the routers; a client without credentials (or with a wrong password) is refused when
# it opens its session, while the right credentials open one; only router-to-router links get
# the routers' rights; a robot's attempts to write to the library are refused, and robots
# cannot read another robot's trajectory or publish its feedback; the role x action table (who
# may query, command which robot, store: every cell asserted, see section 3b); who may run a
# coaching session, watch it, and publish on a robot's coaching key (3c); killing one generalizer
# replica during a stream of 200 queries leaves none unanswered (by get with the Rust client's
# retries, and by put with the replicas' take-over, every answer a policy); killing and
# restarting the library loses no acknowledged demonstration. It prints what each host holds,
# and the end-to-end latency (p50/p99) and queries per second through the routers.
#
#   sudo deploy/lab/run.sh        (DMPLAB_BIN=path/to/dmplab to use another binary;
#                                  DMPLAB_LAB_KEEP=1 keeps the logs in /tmp/dmplab-lab.*)
#
# Needs root and `ip netns`. Without them it prints why and exits 0 (skipped), except with
# CI=true: there a lab that cannot run fails (exit 1 with the reason), it never skips. zenohd is
# installed into ~/.cache/dmplab-zenohd on first use and reused afterwards. Exits non-zero if
# any check fails. The namespaces, the processes and the users that install.sh created for the
# run (dl<pid>-<role>) are removed on exit, also on failure or Ctrl-C.
set -uo pipefail

here=$(cd "$(dirname "$0")" && pwd)
deploy=$(dirname "$here")
target=${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}
dmplab=${DMPLAB_BIN:-$target/release/dmplab}
zenohd_root=$HOME/.cache/dmplab-zenohd
# The transports the router config (deploy/zenohd/router.json5) uses, and nothing else: TCP and
# TLS links and usrpwd authentication (access control is in zenoh's core). Without QUIC,
# WebSocket, UDP, Unix sockets, compression and public-key auth the router has less to attack
# and fewer crates to build (no quinn, tungstenite, rsa, lz4). For those, build zenohd with its
# defaults.
zenohd_features=zenoh/transport_tcp,zenoh/transport_tls,zenoh/auth_usrpwd
zenohd=$zenohd_root/bin/zenohd
probe=$target/release/dmplab-lab-probe

export RUST_BACKTRACE=0
say() { echo "lab: $*"; }
skip() { # skip REASON: the lab cannot run here; a failure in CI, a skip elsewhere
  if [ "${CI:-}" = true ]; then
    say "FAIL: the lab cannot run: $* (CI=true: a lab that cannot run fails, it is not skipped)"
    exit 1
  fi
  say "skipped: $*"
  exit 0
}
die() {
  say "FAIL: $*"
  exit 1
}

# --- can we run here? -------------------------------------------------------------------------
[ "$(id -u)" -eq 0 ] || skip "network namespaces need root (running as $(id -un))"
command -v ip >/dev/null 2>&1 || skip "no ip command (iproute2)"
if ! ip netns add "dmplab-check-$$" 2>/dev/null; then
  skip "ip netns does not work here"
fi
ip netns del "dmplab-check-$$"
for tool in setpriv useradd userdel openssl; do
  command -v $tool >/dev/null 2>&1 || die "$tool is needed (setpriv: util-linux; useradd, userdel: passwd; openssl)"
done
[ -x "$dmplab" ] || die "no dmplab binary at $dmplab (cargo build --release -p dmplab)"

# --- tools ------------------------------------------------------------------------------------
if ! { [ -x "$zenohd" ] && "$zenohd" --version 2>/dev/null | grep -q 'zenohd v1\.10\.2'; }; then
  say "installing zenohd 1.10.2 into $zenohd_root"
  cargo install zenohd --version 1.10.2 --locked --root "$zenohd_root" \
    --no-default-features --features "$zenohd_features" || die "cargo install zenohd"
fi
say "building the probe (deploy/lab/probe)"
CARGO_TARGET_DIR=$target cargo build --quiet --release --locked \
  --manifest-path "$here/probe/Cargo.toml" || die "building deploy/lab/probe"

# --- state and clean-up -----------------------------------------------------------------------
work=$(mktemp -d /tmp/dmplab-lab.XXXXXX)
chmod 755 "$work" # the services run as their roles' users, from the hosts' trees below it
mkdir -p "$work/log"
cd "$work" || die "cd $work"
tag=$$
# The users install.sh creates for this run, dl<pid>-<role>: they never collide with a real
# installation on this machine, nor with another run of the lab.
users=dl$tag-
all_roles=(router library importer coach generalizer client operator agent-arm agent-hoap agent-humanoid)
declare -A addr=([a]=10.77.0.11 [b]=10.77.0.12 [c]=10.77.0.13 [d]=10.77.0.14)
declare -A roles=([a]=router,library,importer,coach [b]=router,generalizer
  [c]=agent-arm,agent-hoap,agent-humanoid [d]=router,client,operator)
routers=(a b d)
declare -A pid=()
namespaces=()
results=()
failed=0

cleanup() {
  local p ns r
  exec 2>/dev/null # no job-control chatter about the processes killed below
  for p in "${pid[@]}"; do kill -9 "$p" 2>/dev/null; done
  for ns in "${namespaces[@]}"; do
    # Whatever still runs in our namespaces was started by this script.
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$p" 2>/dev/null; done
  done
  sleep 0.2
  for ns in "${namespaces[@]}"; do ip netns del "$ns" 2>/dev/null; done
  for r in "${all_roles[@]}"; do
    if id "$users$r" >/dev/null 2>&1; then userdel "$users$r" 2>/dev/null; fi
  done
  cd / || true
  if [ "${DMPLAB_LAB_KEEP:-0}" = 1 ]; then
    say "logs kept in $work/log"
  else
    rm -rf "$work"
  fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

ns() { echo "dmplab-$tag-$1"; }
on() { # on HOST CMD...: run in HOST's namespace and wait for it (a signal still interrupts)
  local host=$1
  shift
  ip netns exec "$(ns "$host")" "$@" &
  wait $!
}
start() { # start NAME HOST CMD...: run in the background, log to $work/log/NAME.log
  local name=$1 host=$2
  shift 2
  ip netns exec "$(ns "$host")" "$@" >"$work/log/$name.log" 2>&1 &
  pid[$name]=$!
}
stop() { # stop NAME [SIGNAL]
  kill "-${2:-9}" "${pid[$1]}" 2>/dev/null
  wait "${pid[$1]}" 2>/dev/null
  unset "pid[$1]"
}
cfg() { echo "$work/$1/etc/dmplab/config/$2.json5"; }     # cfg HOST ROLE: as installed on HOST
bin() { echo "$work/$1/usr/local/bin/$2"; }                # bin HOST dmplab|zenohd
run_as() { echo "setpriv --reuid=$users$1 --regid=$users$1 --init-groups"; } # run_as ROLE
check() { # check PASS|FAIL TEXT
  results+=("$1: $2")
  echo "$1: $2"
  [ "$1" = PASS ] || failed=1
}
verdict() { # verdict CONDITION-EXIT-CODE TEXT
  if [ "$1" -eq 0 ]; then check PASS "$2"; else check FAIL "$2"; fi
}
alive() { # alive HOST KEY COUNT: waits (20 s at most) for COUNT tokens seen from HOST
  on "$1" "$probe" alive "$(cfg "$1" client)" "$2" "$3" 20
}
dump_logs() {
  local f
  for f in "$work"/log/*.log; do
    echo "---- $(basename "$f") (last 15 lines)"
    tail -n 15 "$f"
  done
}

# --- network: four hosts on a bridge in a fifth namespace --------------------------------------
say "building hosts $(ns a) .. $(ns d) on 10.77.0.0/24"
sw=$(ns sw)
ip netns add "$sw" && namespaces+=("$sw") || die "ip netns add"
ip -n "$sw" link set lo up
ip -n "$sw" link add br0 type bridge
ip -n "$sw" link set br0 up
for h in a b c d; do
  ip netns add "$(ns $h)" && namespaces+=("$(ns $h)") || die "ip netns add"
  ip link add eth0 netns "$(ns $h)" type veth peer name "port-$h" netns "$sw" || die "veth for $h"
  ip -n "$sw" link set dev "port-$h" master br0 up
  ip -n "$(ns $h)" addr add "${addr[$h]}/24" dev eth0
  ip -n "$(ns $h)" link set eth0 up
  ip -n "$(ns $h)" link set lo up
done

# --- installation: as a lab admin would, with fresh passwords and certificates --------------------
# The admin makes the secrets and the routers' certificates once; each host then gets only what
# its roles need from deploy/install.sh (its users created on this machine, its files below
# $work/<host>). The robot PC C runs no router: its agents connect to B's.
say "installing every host with deploy/install.sh (users $users<role>)"
bash "$deploy/passwords.sh" "$work/secrets" >/dev/null || die "passwords.sh"
certs=()
for h in "${routers[@]}"; do certs+=("router-$h=${addr[$h]}"); done
bash "$deploy/make-certs.sh" "$work/pki" "${certs[@]}" >/dev/null || die "make-certs.sh"
for h in a b c d; do
  if [[ ${roles[$h]} == *router* ]]; then
    where=(--tls "$work/pki/router-$h")
  else
    where=(--connect "tcp/${addr[b]}:7447")
  fi
  ROOT=$work/$h DMPLAB_USER_PREFIX=$users bash "$deploy/install.sh" --roles "${roles[$h]}" \
    --secrets "$work/secrets" "${where[@]}" "$dmplab" >"$work/log/install-$h.log" 2>&1 || {
    cat "$work/log/install-$h.log"
    die "install.sh on host $h"
  }
done
# router.env as the admin fills it in: the routers each one connects to; on B, which the robot
# PC uses, also a listener on its address (-l replaces router.json5's listeners: all three).
router_env() { # router_env HOST PEERS LISTEN
  sed -i -e "s#^DMPLAB_ROUTER_PEERS=.*#DMPLAB_ROUTER_PEERS=$2#" \
    -e "s#^DMPLAB_ROUTER_LISTEN=.*#DMPLAB_ROUTER_LISTEN=$3#" "$work/$1/etc/dmplab/router.env"
}
router_env b "-e tls/${addr[d]}:7448" \
  "-l tcp/127.0.0.1:7447 -l tls/0.0.0.0:7448 -l tcp/${addr[b]}:7447"
router_env a "-e tls/${addr[b]}:7448 -e tls/${addr[d]}:7448" ""
# Sessions for the checks: no credentials; a wrong password; and TLS clients of D's router
# listener with D's own certificates, logged in as client or as the router.
cat >"$work/anonymous.json5" <<'EOF'
{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:7447"] }, scouting: { multicast: { enabled: false } } }
EOF
sed 's/password: "[^"]*"/password: "not-the-password"/' "$(cfg d client)" >"$work/wrong-password.json5"
tls_session() { # tls_session CERT USER: a TLS client of D's router with D's CERT.{crt,key}
  local tls=$work/d/etc/dmplab/tls
  local pw
  pw=$(sed -n "s/^$2://p" "$work/secrets/passwords")
  cat <<EOF
{ mode: "client", connect: { endpoints: ["tls/${addr[d]}:7448"] },
  scouting: { multicast: { enabled: false } },
  transport: {
    link: { tls: { root_ca_certificate: "$tls/ca.crt", connect_certificate: "$tls/$1.crt",
      connect_private_key: "$tls/$1.key", enable_mtls: true, verify_name_on_connect: true } },
    auth: { usrpwd: { user: "$2", password: "$pw" } },
  },
}
EOF
}
tls_session connect client >"$work/tls-connect-client.json5"
tls_session connect router >"$work/tls-connect-router.json5"
tls_session listen client >"$work/tls-listen-client.json5"

# --- 0. what each host holds --------------------------------------------------------------------
holdings() { # holdings HOST: "path owner:group mode" of each file installed on HOST, sorted
  (cd "$work/$1" && find . -type f -printf '%P %u:%g %m\n' | sort)
}
for h in a b c d; do
  say "host $h (${roles[$h]}) holds:"
  holdings $h | sed 's/^/    /'
done
# The robot PC: its agents' configs, the dmplab binary and the agent unit; nothing else.
expected_c=$(
  for r in agent-arm agent-hoap agent-humanoid; do
    echo "etc/dmplab/config/$r.json5 root:$users$r 640"
  done
  echo "etc/systemd/system/dmplab-agent@.service root:root 644"
  echo "usr/local/bin/dmplab root:root 755"
)
[ "$(holdings c)" = "$(sort <<<"$expected_c")" ]
verdict $? "the robot PC (C) holds only its agents' configs, each root:${users}agent-<id> 0640, the dmplab binary and the agent unit: no password dictionary, no router config, no TLS key or certificate"
leaks=0
while IFS=: read -r user pw; do
  case $user in agent-arm | agent-hoap | agent-humanoid) continue ;; esac
  if grep -rqF -- "$pw" "$work/c"; then
    leaks=$((leaks + 1))
    say "host c holds the password of $user"
  fi
done <"$work/secrets/passwords"
if grep -rqs "PRIVATE KEY" "$work/c/etc"; then
  leaks=$((leaks + 1))
  say "host c holds a private key"
fi
[ $leaks -eq 0 ]
verdict $? "no file of the robot PC holds another role's password (router, library, generalizer, importer, client) or any private key"
# Every secret of every host is readable by its own role's user, and by no other role's user
# of that host (root aside).
secrets_of() { # secrets_of ROLE: the files of a host that hold ROLE's secrets
  case $1 in
    router) echo etc/dmplab/router.json5 etc/dmplab/passwords etc/dmplab/tls/listen.key \
      etc/dmplab/tls/connect.key ;;
    *) echo "etc/dmplab/config/$1.json5" ;;
  esac
}
wrong=0 tried=0
for h in a b c d; do
  IFS=, read -r -a here_roles <<<"${roles[$h]}"
  for owner in "${here_roles[@]}"; do
    for f in $(secrets_of "$owner"); do
      for reader in "${here_roles[@]}"; do
        tried=$((tried + 1))
        # shellcheck disable=SC2046 # run_as ROLE is a list of flags
        $(run_as "$reader") test -r "$work/$h/$f"
        readable=$?
        [ "$reader" = "$owner" ]
        if [ $readable -ne $? ]; then
          wrong=$((wrong + 1))
          say "host $h: $f is $([ $readable -eq 0 ] || echo "not ")readable by $users$reader"
        fi
      done
    done
  done
done
[ $wrong -eq 0 ] && [ $tried -gt 0 ]
verdict $? "each secret is readable by its own role's user only ($tried reads tried, as each user of each host's roles: e.g. on A the library's user cannot read the dictionary or the TLS keys, on C agent-arm's cannot read agent-hoap's config)"

# --- routers: each connects to the routers its router.env names, over TLS -----------------------
say "starting zenohd on hosts ${routers[*]} as ${users}router"
for h in d b a; do
  env_file=$work/$h/etc/dmplab/router.env
  peers=$(sed -n 's/^DMPLAB_ROUTER_PEERS=//p' "$env_file")
  listen=$(sed -n 's/^DMPLAB_ROUTER_LISTEN=//p' "$env_file")
  # The handshake's debug lines say why a session was refused (the authentication checks).
  # shellcheck disable=SC2046,SC2086 # flags, split as the systemd unit splits them
  start "router-$h" "$h" env RUST_LOG=warn,zenoh_transport::unicast::establishment::accept=debug \
    $(run_as router) "$(bin $h zenohd)" \
    -c "$work/$h/etc/dmplab/router.json5" $peers $listen
done
reachable() { # reachable HOST ADDRESS PORT: waits (10 s at most) for a listener
  for _ in $(seq 100); do
    on "$1" bash -c "exec 3<>/dev/tcp/$2/$3" 2>/dev/null && return 0
    sleep 0.1
  done
  return 1
}
for h in "${routers[@]}"; do reachable "$h" 127.0.0.1 7447 || die "no router on host $h"; done
reachable c "${addr[b]}" 7447 || die "B's router does not listen for the robot PC"

# --- services -----------------------------------------------------------------------------------
say "starting the library and the coach (A), two generalizer replicas (B), three robot agents (C), each as its role's user"
start library a $(run_as library) "$(bin a dmplab)" library --data "$work/a/var/lib/dmplab" \
  -c "$(cfg a library)" --instance library-a
start coach a $(run_as coach) "$(bin a dmplab)" coach-service -c "$(cfg a coach)" --instance coach-a
start gen-b1 b $(run_as generalizer) "$(bin b dmplab)" generalizer -c "$(cfg b generalizer)" --instance gen-b1
start gen-b2 b $(run_as generalizer) "$(bin b dmplab)" generalizer -c "$(cfg b generalizer)" --instance gen-b2
for robot in arm hoap humanoid; do
  start "agent-$robot" c $(run_as "agent-$robot") "$(bin c dmplab)" agent --robot "$robot" --id "$robot" \
    -c "$(cfg c "agent-$robot")"
done
alive d 'dmplab/alive/library/*' 1 || {
  dump_logs
  die "the library is not visible from host D"
}
on a $(run_as importer) "$(bin a dmplab)" seed -c "$(cfg a importer)" >"$work/log/seed.log" 2>&1 || {
  dump_logs
  die "seeding through the importer role failed"
}
alive d 'dmplab/alive/generalizer/*' 2 && alive d 'dmplab/alive/agent/*' 3 &&
  alive d 'dmplab/alive/coach/*' 1 || {
  dump_logs
  die "the generalizers, agents or the coach are not visible from host D"
}
client() { on d $(run_as client) "$(bin d dmplab)" "$@"; } # client ARGS...: dmplab on D as the client
operator() { on d $(run_as operator) "$(bin d dmplab)" "$@"; } # operator ARGS...: as the operator

# --- 1. the robot demo across the hosts --------------------------------------------------------
say "the robot tour on host D, as the operator (the role that may command the robots)"
operator tour --part robots -c "$(cfg d operator)" >"$work/log/tour.log" 2>&1
rc=$?
sed 's/^/  /' "$work/log/tour.log" | grep -v '^  $'
verdict $rc "every robot completes its queries through the routers (tour --part robots from D as the operator: generalizers on B, agents on C through B's router, library on A)"

# --- latency and throughput through the routers (D -> B, library on A) ---------------------------
bench_cmd="dmplab query reaching 0.35 -0.05 -c client.json5"
client query reaching 0.35 -0.05 -c "$(cfg d client)" --repeat 20 --id-prefix warm >/dev/null 2>&1
latency=$(client query reaching 0.35 -0.05 -c "$(cfg d client)" --repeat 500 \
  --concurrency 1 --id-prefix lat 2>&1)
throughput=$(client query reaching 0.35 -0.05 -c "$(cfg d client)" --repeat 2000 \
  --concurrency 16 --id-prefix qps 2>&1)

# --- 2. authentication: refused when the session opens ------------------------------------------
# The probe's `open` exits 3 when a router accepted the connection and then refused the session
# in the handshake, 4 when no router listened, 0 when the session opened (even a session that
# may then do nothing: that is "connected but denied", not a refusal). D's router says why it
# refused in its log: the authentication step (usrpwd, in the handshake's OpenSyn) failed.
open_session() { # open_session NAME CONFIG: prints the probe's exit code; output in log/NAME.log
  on d "$probe" open "$2" >"$work/log/$1.log" 2>&1
  echo $?
}
said() { grep -c "$1" "$work/log/router-d.log"; } # said TEXT: how often D's router logged TEXT
no_usrpwd="UsrPwd extension - Recv InitSyn. Expected extension" # no credentials at all
bad_password="UsrPwd extension - Recv OpenSyn. Invalid password"
client_eku="certificate does not allow extended key usage for client authentication"
n=$(said "$no_usrpwd")
rc=$(open_session anonymous "$work/anonymous.json5")
sleep 0.2
[ "$rc" -eq 3 ] && [ "$(said "$no_usrpwd")" -gt "$n" ]
verdict $? "a client without credentials is refused when it opens its session (probe exit $rc: the router accepted the connection and closed it in the handshake; router D: \"$no_usrpwd\")"
n=$(said "$bad_password")
rc=$(open_session wrong-password "$work/wrong-password.json5")
sleep 0.2
[ "$rc" -eq 3 ] && [ "$(said "$bad_password")" -gt "$n" ]
verdict $? "a client with a wrong password is refused when it opens its session (probe exit $rc; router D: \"$bad_password\")"
rc=$(open_session right-password "$(cfg d client)")
[ "$rc" -eq 0 ]
verdict $? "the client role's own credentials open a session on the same router (control, probe exit $rc)"
n=$(said "$client_eku")
rc=$(open_session tls-listen-client "$work/tls-listen-client.json5")
sleep 0.2
[ "$rc" -eq 3 ] && [ "$(said "$client_eku")" -gt "$n" ]
verdict $? "a session presenting a router's listen certificate as its client certificate is refused (probe exit $rc; router D: \"$client_eku\")"

# --- 3. access control --------------------------------------------------------------------------
demo_json() { # demo_json ID QUERY: a valid 2-DOF demonstration with 40 samples
  awk -v id="$1" -v q="$2" 'BEGIN {
    printf "{\"id\": \"%s\", \"query\": [%s], \"times\": [", id, q
    for (j = 0; j < 40; j++) printf "%s%.3f", (j ? ", " : ""), j * 0.025
    printf "], \"positions\": ["
    for (j = 0; j < 40; j++) { s = j / 39; m = s*s*s*(10 - 15*s + 6*s*s)
      printf "%s%.6f, %.6f", (j ? ", " : ""), q * m, 0.5 * q * m }
    printf "]}"
  }'
}
tasks_json() { client tasks --json -c "$(cfg d client)" 2>/dev/null; }
before=$(tasks_json)
demo_json robot1 0.3 >"$work/robot-demo.json"
# The refused store gets no reply at all: the import waits its 10 s out, meanwhile the next checks.
on c $(run_as agent-arm) "$(bin c dmplab)" import "$work/robot-demo.json" --task lab-acl \
  -c "$(cfg c agent-arm)" >"$work/log/robot-import.log" 2>&1 &
robot_import=$!
on c "$probe" put "$(cfg c agent-arm)" dmplab/library/lab-acl/demos/robot1 "$(demo_json robot1 0.3)"

# A robot publishing another robot's feedback, subscribing to another robot's trajectory.
on d "$probe" sub "$(cfg d client)" dmplab/robots/hoap/feedback 2.5 >"$work/feedback-sub.out" &
sub_pid=$!
sleep 0.8
on c "$probe" put "$(cfg c agent-arm)" dmplab/robots/hoap/feedback "forged"
on c "$probe" put "$(cfg c agent-hoap)" dmplab/robots/hoap/feedback "own"
wait $sub_pid
grep -q '^received 1$' "$work/feedback-sub.out"
verdict $? "a robot cannot publish another robot's feedback (hoap's own: 1 sample, arm's forged: none)"
# hoap's trajectory, subscribed to by arm's and hoap's agents and by two TLS clients of D's
# router with D's connect certificate: one logged in as client, one as the router. Only the
# router rule lets a session other than hoap's see the trajectory.
trajectory_sub() { # trajectory_sub HOST CONFIG OUT
  on "$1" "$probe" sub "$2" dmplab/robots/hoap/trajectory 3 >"$work/$3.out" &
}
trajectory_sub c "$(cfg c agent-arm)" arm-sub
arm_sub=$!
trajectory_sub c "$(cfg c agent-hoap)" hoap-sub
hoap_sub=$!
trajectory_sub d "$work/tls-connect-client.json5" tls-client-sub
tls_client_sub=$!
trajectory_sub d "$work/tls-connect-router.json5" tls-router-sub
tls_router_sub=$!
sleep 0.8
operator query hoap-reach 0.15 -0.17 -0.015 --robot hoap -c "$(cfg d operator)" >/dev/null 2>&1
wait $arm_sub $hoap_sub $tls_client_sub $tls_router_sub
got() { tail -1 "$work/$1.out"; }
grep -q '^received 0$' "$work/arm-sub.out" && grep -q '^received 1$' "$work/hoap-sub.out"
verdict $? "a robot cannot subscribe to another robot's trajectory (hoap's probe: $(got hoap-sub), arm's: $(got arm-sub))"
grep -q '^received 0$' "$work/tls-client-sub.out" && grep -q '^received 1$' "$work/tls-router-sub.out"
verdict $? "only router-to-router links get the router rule: a TLS session with a router's connect certificate but the client's login is no router ($(got tls-client-sub) of hoap's trajectory), with the router's login it is ($(got tls-router-sub), control)"

wait $robot_import
import_rc=$?
after=$(tasks_json)
[ -n "$before" ] && [ "$before" = "$after" ] && [ $import_rc -ne 0 ]
verdict $? "a robot's writes to the library are refused (put on demos/<id>, store by dmplab import; task list and versions unchanged)"
on a "$probe" put "$(cfg a importer)" dmplab/library/lab-acl/demos/imp1 "$(demo_json imp1 0.3)"
sleep 1
tasks_json | grep -q '"task":"lab-acl"'
verdict $? "the importer's put on demos/<id> is stored (control)"

# --- 3b. who may do what: the role x action table ------------------------------------------------
# Each cell is one action by one role's session, observed by a session that sees everything (a
# TLS session of D's router with D's connect certificate and the router's login: the router
# rule). "refused" is what Zenoh's ACL makes observable: a refused get ends at once without any
# reply (the router's ingress interceptor answers it with the final response, not a timeout);
# a refused put vanishes. So a refused cell is: no reply (get), no answer on
# dmplab/policies/... (put), nothing with its request id on the robot's trajectory key and no
# report from the robot's agent. An executed cell: the policy (get) or its answer (put), the
# policy on the trajectory key and the agent's report, each carrying the cell's request id.
# Without credentials or with a wrong password there is no session: the probe's open fails in
# the handshake (exit 3), as in section 2.
query_of() { # query_of ROBOT-TASK: the first query of the tour's row for that task, as "a,b,..."
  awk -v t="$1" '$2 == t { print; exit }' "$work/log/tour.log" | grep -o '([^)]*)' | head -1 |
    tr -d '() '
}
arm_q=$(query_of arm-throw)
hoap_q=$(query_of hoap-reach)
[ -n "$arm_q" ] && [ -n "$hoap_q" ] || check FAIL "the tour printed no arm-throw or hoap-reach query for the access table"
observer=$work/tls-connect-router.json5
actions=(query-get query-robot query-put exec-arm-get exec-arm-put exec-hoap-get exec-hoap-put store)
declare -A action_title=([query-get]="query (get)" [query-robot]="query naming arm"
  [query-put]="query (put)" [exec-arm-get]="execute arm (get)" [exec-arm-put]="execute arm (put)"
  [exec-hoap-get]="execute hoap (get)" [exec-hoap-put]="execute hoap (put)" [store]="store")
table_roles=(client operator importer agent-arm agent-hoap no-credentials wrong-password)
# As designed (deploy/README.md, docs/reliability.md): one word per action, in the order above.
declare -A designed=(
  [client]="answered invalid answered refused refused refused refused refused"
  [operator]="answered invalid answered executed executed executed executed refused"
  [importer]="answered invalid answered refused refused refused refused stored"
  [agent-arm]="answered invalid refused refused refused refused refused refused"
  [agent-hoap]="answered invalid refused refused refused refused refused refused"
  [no-credentials]="no-session no-session no-session no-session no-session no-session no-session no-session"
  [wrong-password]="no-session no-session no-session no-session no-session no-session no-session no-session"
)
actor_of() { # actor_of ROLE: "HOST CONFIG" of the session the role's cells use
  case $1 in
    client | operator) echo "d $(cfg d "$1")" ;;
    importer) echo "a $(cfg a importer)" ;;
    agent-*) echo "c $(cfg c "$1")" ;;
    no-credentials) echo "d $work/anonymous.json5" ;;
    wrong-password) echo "d $work/wrong-password.json5" ;;
  esac
}
request_json() { # request_json QUERY ID [ROBOT]
  echo "{\"query\": [$1], \"requestId\": \"$2\"${3:+, \"robot\": \"$3\"}}"
}
# cell_args ACTION ID: sets `cell` to the probe's VERB KEY PAYLOAD and the WATCH keys of ACTION
# (request id, or store task, ID)
cell_args() {
  local robot task q
  case $1 in
    query-get) cell=(get dmplab/generalizer/reaching/query "$(request_json 0.35,-0.05 "$2")"
      'dmplab/robots/*/trajectory') ;;
    query-robot) cell=(get dmplab/generalizer/reaching/query "$(request_json 0.35,-0.05 "$2" arm)"
      dmplab/robots/arm/trajectory dmplab/robots/arm/report) ;;
    query-put) cell=(put dmplab/generalizer/reaching/query "$(request_json 0.35,-0.05 "$2")"
      "dmplab/policies/reaching/$2") ;;
    exec-*)
      robot=${1#exec-}
      robot=${robot%-*}
      if [ "$robot" = arm ]; then task=arm-throw q=$arm_q; else task=hoap-reach q=$hoap_q; fi
      if [[ $1 == *-get ]]; then
        cell=(get "dmplab/robots/$robot/execute/$task" "$(request_json "$q" "$2")"
          "dmplab/robots/$robot/trajectory" "dmplab/robots/$robot/report")
      else
        cell=(put "dmplab/robots/$robot/execute/$task" "$(request_json "$q" "$2")"
          "dmplab/policies/$task/$2" "dmplab/robots/$robot/trajectory" "dmplab/robots/$robot/report")
      fi
      ;;
    store) cell=(get "dmplab/library/$2/store"
      "{\"task\": \"$2\", \"demonstrations\": [$(demo_json s1 0.3)]}" "dmplab/library/$2/changed") ;;
  esac
}
# signature ACTION WORD: the probe's output a cell of that outcome prints (seen: 1 for "some")
signature() {
  local get=0 watches
  case $1 in *-get | query-robot | store) get=1 ;; esac
  case $1 in query-get | query-put | store) watches=1 ;; query-robot | exec-*-get) watches=2 ;; *) watches=3 ;; esac
  zeros=$(printf '0,%.0s' $(seq $watches)) ones=$(printf '1,%.0s' $(seq $watches))
  zeros=${zeros%,} ones=${ones%,}
  case $2 in
    refused) [ $get -eq 1 ] && echo "reply=none seen=$zeros" || echo "reply=- seen=$zeros" ;;
    answered) [ $get -eq 1 ] && echo "reply=policy seen=$zeros" || echo "reply=- seen=$ones" ;;
    invalid) echo "reply=error:ERROR_CODE_INVALID_ARGUMENT seen=$zeros" ;;
    executed) [ $get -eq 1 ] && echo "reply=policy seen=$ones" || echo "reply=- seen=$ones" ;;
    stored) echo "reply=ack seen=$ones" ;;
    no-session) echo "no-session" ;;
  esac
}
# run_cell ROLE ACTION WORD: prints the cell's observation, normalized like `signature`
run_cell() {
  local host config id window out rc
  read -r host config <<<"$(actor_of "$1")"
  id="acl-$1-$2"
  [ "$2" = store ] && id="lab-acl-store-$1"
  # Cells designed to see everything end as soon as they do; the others watch for 3 s.
  window=3
  case $3 in executed | stored | answered) [[ $(signature "$2" "$3") == *seen=1* ]] && window=30 ;; esac
  local cell
  cell_args "$2" "$id"
  out=$(on "$host" "$probe" act "$config" "$observer" "${cell[0]}" "${cell[1]}" "${cell[2]}" "$id" \
    "$window" "${cell[@]:3}" 2>>"$work/log/acl-cells.log")
  rc=$?
  if [ $rc -eq 3 ]; then
    echo no-session
  elif [ $rc -ne 0 ]; then
    echo "probe-exit-$rc"
  else
    sed -E 's/seen=.*/&,/; s/([=,])[1-9][0-9]*,/\11,/g; s/([=,])[1-9][0-9]*,/\11,/g; s/,$//' <<<"$out"
  fi
}
say "the role x action table: each role's session tries each action (the rows run in parallel)"
mkdir -p "$work/acl"
rows=()
for role in "${table_roles[@]}"; do
  (
    read -r -a words <<<"${designed[$role]}"
    for k in "${!actions[@]}"; do
      echo "${actions[$k]} ${words[$k]} $(run_cell "$role" "${actions[$k]}" "${words[$k]}")"
    done >"$work/acl/$role"
  ) &
  rows+=($!)
done
wait "${rows[@]}"
printf '  %-15s' role
for a in "${actions[@]}"; do printf ' | %-18s' "${action_title[$a]}"; done
echo
for role in "${table_roles[@]}"; do
  printf '  %-15s' "$role"
  while read -r action word observed; do
    if [ "$observed" = "$(signature "$action" "$word")" ]; then
      printf ' | %-18s' "$word PASS"
      results+=("PASS: access $role x $action: $word")
    else
      printf ' | %-18s' "$word FAIL"
      check FAIL "access $role x $action: designed $word ($(signature "$action" "$word")), observed $observed"
    fi
  done <"$work/acl/$role"
  echo
done
cells=$(cat "$work"/acl/* | wc -l)
[ "$cells" -eq $((${#table_roles[@]} * ${#actions[@]})) ]
verdict $? "the role x action table: $cells cells, each as designed unless listed as FAIL above (refused: a get ends without a reply, a put vanishes; nothing on the robot's trajectory key, no report)"

# --- 3c. coaching: who may run a session, watch it, and publish on a robot's coaching key ----------
# The operator starts a session (it may move a robot, so it is the operator's right, like
# execute), a client may read its status but its start is refused (no reply: UNAVAILABLE) and
# starts nothing; the operator aborts the session. A robot cannot publish on another robot's
# coaching key (which the agent executes) nor subscribe to it; the coach can (the control).
say "coaching: sessions on the coach (A) from D, as the operator and as the client"
coach_start() { # coach_start ROLE SESSION: dmplab coach start on D as ROLE, learning only (no robot)
  on d $(run_as "$1") "$(bin d dmplab)" coach start "$2" --task lab-coach --query 0.25 \
    --dofs d1,d2 -c "$(cfg d "$1")"
}
coach_start operator lab-op >"$work/log/coach-start-operator.log" 2>&1
op_start=$?
client coach status lab-op -c "$(cfg d client)" >"$work/log/coach-status-client.log" 2>&1
cl_status=$?
coach_start client lab-cl >"$work/log/coach-start-client.log" 2>&1
cl_start=$?
operator coach status lab-cl -c "$(cfg d operator)" >"$work/log/coach-status-refused.log" 2>&1
operator coach abort lab-op -c "$(cfg d operator)" >"$work/log/coach-abort-operator.log" 2>&1
op_abort=$?
[ $op_start -eq 0 ] && [ $cl_status -eq 0 ] && [ $op_abort -eq 0 ]
verdict $? "the operator may start and abort a coaching session, the client may read its status (exits $op_start, $cl_status, $op_abort)"
[ $cl_start -ne 0 ] && grep -q UNAVAILABLE "$work/log/coach-start-client.log" &&
  grep -q 'no coaching session "lab-cl"' "$work/log/coach-status-refused.log"
verdict $? "a client's start of a coaching session is refused (exit $cl_start, no reply: UNAVAILABLE) and no session lab-cl runs (the coach says so)"
coaching_sub() { # coaching_sub CONFIG OUT: hoap's coaching key, for 2.5 s
  on c "$probe" sub "$1" dmplab/robots/hoap/coaching 2.5 >"$work/$2.out" &
}
coaching_sub "$(cfg c agent-hoap)" hoap-coaching
hoap_coaching=$!
coaching_sub "$(cfg c agent-arm)" arm-coaching
arm_coaching=$!
sleep 0.8
on c "$probe" put "$(cfg c agent-arm)" dmplab/robots/hoap/coaching "forged"
on a "$probe" put "$(cfg a coach)" dmplab/robots/hoap/coaching "coach"
wait $hoap_coaching $arm_coaching
grep -q '^received 1$' "$work/hoap-coaching.out" && grep -q '^received 0$' "$work/arm-coaching.out"
verdict $? "a robot cannot publish on another robot's coaching key nor subscribe to it (hoap's probe: $(got hoap-coaching) of the coach's and arm's puts; arm's probe: $(got arm-coaching))"

# --- 4. a generalizer replica dies during a stream of 200 queries ------------------------------
# The victim is frozen (SIGSTOP) for 0.4 s before its SIGKILL, so that the requests it was to
# answer are certainly in flight when it dies (a kill between two requests would prove nothing).
kill_during() { # kill_during REPLICA PREFIX [--put]
  local replica=$1 prefix=$2
  shift 2
  client query reaching 0.35 -0.05 -c "$(cfg d client)" --repeat 200 --concurrency 16 \
    --rate 100 --id-prefix "$prefix" "$@" >"$work/log/$prefix.log" 2>&1 &
  local bench=$!
  sleep 0.6
  kill -STOP "${pid[$replica]}"
  sleep 0.4
  stop "$replica" 9
  wait $bench
  local rc=$?
  sed 's/^/  /' "$work/log/$prefix.log"
  return $rc
}
slowest() { grep -o 'max [0-9.]* ms' "$work/log/$1.log" | head -1; }
kill_during gen-b1 kill-get
verdict $? "kill -9 of replica gen-b1 during 200 queries by get: none unanswered ($(slowest kill-get): its share was retried by the client with the same request ids)"
start gen-b3 b $(run_as generalizer) "$(bin b dmplab)" generalizer -c "$(cfg b generalizer)" --instance gen-b3
alive d 'dmplab/alive/generalizer/*' 2 || check FAIL "replica gen-b3 did not come up"
sleep 0.5
# By put, the benchmark counts an answer only when it carries a policy; a probe on D checks the
# same from its own subscription: each of the 200 requests got an actual policy, and no error.
on d "$probe" policies "$(cfg d client)" reaching kill-put 200 30 >"$work/kill-put-policies.out" 2>&1 &
policies_probe=$!
for _ in $(seq 50); do
  grep -q '^subscribed$' "$work/kill-put-policies.out" && break
  sleep 0.1
done
kill_during gen-b2 kill-put --put
rc=$?
wait $policies_probe
policies_rc=$?
sed -n '2,$s/^/  /p' "$work/kill-put-policies.out"
taken=$(grep -o 'taking over unanswered requests.*requests=[0-9]*' "$work/log/gen-b3.log" |
  awk -F= '{ n += $NF } END { print n + 0 }')
[ $rc -eq 0 ] && [ $policies_rc -eq 0 ]
verdict $? "kill -9 of replica gen-b2 during 200 queries by put: none unanswered, every answer a policy ($(sed -n 2p "$work/kill-put-policies.out" | cut -d, -f1); ${taken:-0} taken over by gen-b3, $(slowest kill-put))"

# --- 5. the library is killed and restarted: no acknowledged demonstration is lost ---------------
mkdir -p "$work/demos"
imports=40
for k in $(seq 1 $imports); do
  demo_json "r$k" "$((100 + k))e-3" >"$work/demos/r$k.json"
done
touch "$work/acked"
(
  for k in $(seq 1 $imports); do
    if on a $(run_as importer) "$(bin a dmplab)" import "$work/demos/r$k.json" --task lab-restart \
      -c "$(cfg a importer)" >>"$work/log/imports.log" 2>&1; then
      echo "r$k" >>"$work/acked"
    fi
  done
) &
importer=$!
# Kill it mid-stream: once a few imports are acknowledged.
for _ in $(seq 200); do
  [ "$(wc -l <"$work/acked")" -ge 8 ] && break
  sleep 0.05
done
stop library 9
wait $importer
start library2 a $(run_as library) "$(bin a dmplab)" library --data "$work/a/var/lib/dmplab" \
  -c "$(cfg a library)" --instance library-a2
alive d 'dmplab/alive/library/*' 1
snapshot=$(on d "$probe" get "$(cfg d client)" 'dmplab/library/lab-restart/examples?format=json' 10)
acked=$(wc -l <"$work/acked")
lost=0
while read -r id; do
  grep -q "\"id\":\"$id\"" <<<"$snapshot" || lost=$((lost + 1))
done <"$work/acked"
stored=$(grep -o '"id":"r[0-9]*"' <<<"$snapshot" | wc -l)
[ "$acked" -gt 0 ] && [ "$acked" -lt $imports ] && [ $lost -eq 0 ]
verdict $? "kill -9 and restart of the library: $acked imports acknowledged before the kill, $lost of them lost ($stored stored)"

# --- summary ------------------------------------------------------------------------------------
echo
say "latency and throughput through the routers (client on D -> router D -> router B -> replicas; library on A):"
echo "  $bench_cmd --repeat 500 --concurrency 1"
sed 's/^/    /' <<<"$latency"
echo "  $bench_cmd --repeat 2000 --concurrency 16"
sed 's/^/    /' <<<"$throughput"
echo
passed=0
for r in "${results[@]}"; do [[ $r == PASS:* ]] && passed=$((passed + 1)); done
if [ $failed -ne 0 ]; then
  dump_logs
  echo "lab: $passed passed, $((${#results[@]} - passed)) failed"
  exit 1
fi
echo "lab: $passed passed, 0 failed"
