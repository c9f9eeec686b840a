#!/usr/bin/env bash
# The namespaced lab: four "machines" as network namespaces on a bridge (10.77.0.0/24, inside
# the namespaces only), each with a real zenohd 1.10.2 router configured by deploy/ (mutual TLS
# between routers, user/password authentication, the default-deny ACL), and the dmplab services
# spread over them as in a real lab:
#
#   host A 10.77.0.11  router, library (dmplab library), seeding and imports (importer role)
#   host B 10.77.0.12  router, two generalizer replicas
#   host C 10.77.0.13  router, the robot agents arm, hoap and humanoid
#   host D 10.77.0.14  router, a client: dmplab robots-demo, queries, benchmarks
#
# Then it checks, printing PASS or FAIL for each: every robot completes its queries through the
# routers; a client without credentials (or with a wrong password) cannot connect; a robot's
# attempts to write to the library are refused, and robots cannot read another robot's
# trajectory or publish its feedback; killing one generalizer replica during a stream of 200
# queries leaves none unanswered (by get with the Rust client's retries, and by put with the
# replicas' take-over); killing and restarting the library loses no acknowledged demonstration.
# It prints the end-to-end latency (p50/p99) and queries per second through the routers.
#
#   sudo deploy/lab/run.sh        (DMPLAB_BIN=path/to/dmplab to use another binary;
#                                  DMPLAB_LAB_KEEP=1 keeps the logs in /tmp/dmplab-lab.*)
#
# Needs root and `ip netns`; without them it prints why and exits 0 (skipped). zenohd is
# installed into ~/.cache/dmplab-zenohd on first use and reused afterwards. Exits non-zero if
# any check fails. Namespaces and processes are removed on exit, also on failure or Ctrl-C.
set -uo pipefail

here=$(cd "$(dirname "$0")" && pwd)
deploy=$(dirname "$here")
target=${CARGO_TARGET_DIR:-$HOME/.cache/dmplab-target}
dmplab=${DMPLAB_BIN:-$target/release/dmplab}
zenohd_root=$HOME/.cache/dmplab-zenohd
zenohd=$zenohd_root/bin/zenohd
probe=$target/release/dmplab-lab-probe

export RUST_BACKTRACE=0
say() { echo "lab: $*"; }
skip() {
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
command -v openssl >/dev/null 2>&1 || die "openssl is needed for the test certificates"
[ -x "$dmplab" ] || die "no dmplab binary at $dmplab (cargo build --release -p dmplab)"

# --- tools ------------------------------------------------------------------------------------
if ! { [ -x "$zenohd" ] && "$zenohd" --version 2>/dev/null | grep -q 'zenohd v1\.10\.2'; }; then
  say "installing zenohd 1.10.2 into $zenohd_root"
  cargo install zenohd --version 1.10.2 --locked --root "$zenohd_root" || die "cargo install zenohd"
fi
say "building the probe (deploy/lab/probe)"
CARGO_TARGET_DIR=$target cargo build --quiet --release --locked \
  --manifest-path "$here/probe/Cargo.toml" || die "building deploy/lab/probe"

# --- state and clean-up -----------------------------------------------------------------------
work=$(mktemp -d /tmp/dmplab-lab.XXXXXX)
mkdir -p "$work/log"
tag=$$
declare -A addr=([a]=10.77.0.11 [b]=10.77.0.12 [c]=10.77.0.13 [d]=10.77.0.14)
declare -A pid=()
namespaces=()
results=()
failed=0

cleanup() {
  local p ns
  exec 2>/dev/null # no job-control chatter about the processes killed below
  for p in "${pid[@]}"; do kill -9 "$p" 2>/dev/null; done
  for ns in "${namespaces[@]}"; do
    # Whatever still runs in our namespaces was started by this script.
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$p" 2>/dev/null; done
  done
  sleep 0.2
  for ns in "${namespaces[@]}"; do ip netns del "$ns" 2>/dev/null; done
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
cfg() { echo "$work/$1/etc/config/$2.json5"; }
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

# --- configuration: deploy/ as a lab admin would install it, with fresh passwords ---------------
bash "$deploy/make-certs.sh" "$work/pki" router-a=${addr[a]} router-b=${addr[b]} \
  router-c=${addr[c]} router-d=${addr[d]} >/dev/null || die "make-certs.sh"
mkdir -p "$work/etc0/config"
cp "$deploy"/config/*.json5 "$work/etc0/config/"
cp "$deploy/config/passwords" "$deploy/zenohd/router.json5" "$work/etc0/"
bash "$deploy/passwords.sh" "$work/etc0" >/dev/null || die "passwords.sh"
for h in a b c d; do
  etc=$work/$h/etc
  mkdir -p "$etc/tls"
  cp -r "$work/etc0/." "$etc/"
  cp "$work/pki/router-$h/"* "$etc/tls/"
  sed -i "s#/etc/dmplab/#$etc/#g" "$etc/router.json5"
done
# No credentials, and a wrong password.
cat >"$work/anonymous.json5" <<'EOF'
{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:7447"] }, scouting: { multicast: { enabled: false } } }
EOF
sed 's/password: "[^"]*"/password: "not-the-password"/' "$(cfg d client)" >"$work/wrong-password.json5"

# --- routers: each connects to the routers after it, over TLS -----------------------------------
say "starting zenohd on every host"
peers=""
for h in d c b a; do
  # shellcheck disable=SC2086 # $peers is a list of flags
  start "router-$h" "$h" env RUST_LOG=warn "$zenohd" -c "$work/$h/etc/router.json5" $peers
  peers="$peers -e tls/${addr[$h]}:7448"
done
for h in a b c d; do
  for _ in $(seq 100); do
    on "$h" bash -c 'exec 3<>/dev/tcp/127.0.0.1/7447' 2>/dev/null && break
    sleep 0.1
  done
done

# --- services -----------------------------------------------------------------------------------
say "starting the library (A), two generalizer replicas (B), three robot agents (C)"
start library a "$dmplab" library --data "$work/a/data" -c "$(cfg a library)" --instance library-a
start gen-b1 b "$dmplab" generalizer -c "$(cfg b generalizer)" --instance gen-b1
start gen-b2 b "$dmplab" generalizer -c "$(cfg b generalizer)" --instance gen-b2
for robot in arm hoap humanoid; do
  start "agent-$robot" c "$dmplab" agent --robot "$robot" --id "$robot" -c "$(cfg c "agent-$robot")"
done
alive d 'dmplab/alive/library/*' 1 || {
  dump_logs
  die "the library is not visible from host D"
}
on a "$dmplab" seed -c "$(cfg a importer)" >"$work/log/seed.log" 2>&1 || {
  dump_logs
  die "seeding through the importer role failed"
}
alive d 'dmplab/alive/generalizer/*' 2 && alive d 'dmplab/alive/agent/*' 3 || {
  dump_logs
  die "the generalizers or agents are not visible from host D"
}

# --- 1. the robot demo across the hosts --------------------------------------------------------
say "robots-demo on host D"
on d "$dmplab" robots-demo -c "$(cfg d client)" >"$work/log/robots-demo.log" 2>&1
rc=$?
sed 's/^/  /' "$work/log/robots-demo.log" | grep -v '^  $'
verdict $rc "every robot completes its queries through the routers (robots-demo from D: generalizers on B, agents on C, library on A)"

# --- latency and throughput through the routers (D -> B, library on A) ---------------------------
bench_cmd="dmplab query reaching 0.35 -0.05 -c client.json5"
on d "$dmplab" query reaching 0.35 -0.05 -c "$(cfg d client)" --repeat 20 --id-prefix warm \
  >/dev/null 2>&1
latency=$(on d "$dmplab" query reaching 0.35 -0.05 -c "$(cfg d client)" --repeat 500 \
  --concurrency 1 --id-prefix lat 2>&1)
throughput=$(on d "$dmplab" query reaching 0.35 -0.05 -c "$(cfg d client)" --repeat 2000 \
  --concurrency 16 --id-prefix qps 2>&1)

# --- 2. authentication --------------------------------------------------------------------------
on d "$dmplab" tasks -c "$work/anonymous.json5" >"$work/log/anonymous.log" 2>&1
rc=$?
[ $rc -ne 0 ]
verdict $? "a client without credentials cannot connect ($(grep -m1 '^Error' "$work/log/anonymous.log" | cut -d'!' -f1))"
on d "$dmplab" tasks -c "$work/wrong-password.json5" >"$work/log/wrong-password.log" 2>&1
[ $? -ne 0 ]
verdict $? "a client with a wrong password cannot connect"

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
tasks_json() { on d "$dmplab" tasks --json -c "$(cfg d client)" 2>/dev/null; }
before=$(tasks_json)
demo_json robot1 0.3 >"$work/robot-demo.json"
# The refused store gets no reply at all: the import waits its 10 s out, meanwhile the next checks.
on c "$dmplab" import "$work/robot-demo.json" --task lab-acl -c "$(cfg c agent-arm)" \
  >"$work/log/robot-import.log" 2>&1 &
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
on c "$probe" sub "$(cfg c agent-arm)" dmplab/robots/hoap/trajectory 3 >"$work/arm-sub.out" &
arm_sub=$!
on c "$probe" sub "$(cfg c agent-hoap)" dmplab/robots/hoap/trajectory 3 >"$work/hoap-sub.out" &
hoap_sub=$!
sleep 0.8
on d "$dmplab" query hoap-reach 0.15 -0.17 -0.015 --robot hoap -c "$(cfg d client)" >/dev/null 2>&1
wait $arm_sub $hoap_sub
grep -q '^received 0$' "$work/arm-sub.out" && grep -q '^received 1$' "$work/hoap-sub.out"
verdict $? "a robot cannot subscribe to another robot's trajectory (hoap's probe: $(tail -1 "$work/hoap-sub.out"), arm's: $(tail -1 "$work/arm-sub.out"))"

wait $robot_import
import_rc=$?
after=$(tasks_json)
[ -n "$before" ] && [ "$before" = "$after" ] && [ $import_rc -ne 0 ]
verdict $? "a robot's writes to the library are refused (put on demos/<id>, store by dmplab import; task list and versions unchanged)"
on a "$probe" put "$(cfg a importer)" dmplab/library/lab-acl/demos/imp1 "$(demo_json imp1 0.3)"
sleep 1
tasks_json | grep -q '"task":"lab-acl"'
verdict $? "the importer's put on demos/<id> is stored (control)"

# --- 4. a generalizer replica dies during a stream of 200 queries ------------------------------
# The victim is frozen (SIGSTOP) for 0.4 s before its SIGKILL, so that the requests it was to
# answer are certainly in flight when it dies (a kill between two requests would prove nothing).
kill_during() { # kill_during REPLICA PREFIX [--put]
  local replica=$1 prefix=$2
  shift 2
  on d "$dmplab" query reaching 0.35 -0.05 -c "$(cfg d client)" --repeat 200 --concurrency 16 \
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
start gen-b3 b "$dmplab" generalizer -c "$(cfg b generalizer)" --instance gen-b3
alive d 'dmplab/alive/generalizer/*' 2 || check FAIL "replica gen-b3 did not come up"
sleep 0.5
kill_during gen-b2 kill-put --put
rc=$?
taken=$(grep -o 'taking over unanswered requests.*requests=[0-9]*' "$work/log/gen-b3.log" |
  awk -F= '{ n += $NF } END { print n + 0 }')
verdict $rc "kill -9 of replica gen-b2 during 200 queries by put: none unanswered (${taken:-0} taken over by gen-b3, $(slowest kill-put))"

# --- 5. the library is killed and restarted: no acknowledged demonstration is lost ---------------
mkdir -p "$work/demos"
imports=40
for k in $(seq 1 $imports); do
  demo_json "r$k" "$((100 + k))e-3" >"$work/demos/r$k.json"
done
touch "$work/acked"
(
  for k in $(seq 1 $imports); do
    if on a "$dmplab" import "$work/demos/r$k.json" --task lab-restart -c "$(cfg a importer)" \
      >>"$work/log/imports.log" 2>&1; then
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
start library2 a "$dmplab" library --data "$work/a/data" -c "$(cfg a library)" --instance library-a2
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
