#!/usr/bin/env bash
# Test certificates for the TLS links between the lab's routers (deploy/README.md, step 3).
#
#   deploy/make-certs.sh OUTDIR NAME=ADDRESS [NAME=ADDRESS ...]
#   e.g. deploy/make-certs.sh ./tls router-a=192.0.2.11 router-b=192.0.2.12
#
# Writes OUTDIR/ca.crt and OUTDIR/ca.key (a fresh CA, valid 825 days) and, for each router,
# OUTDIR/NAME/router.crt and OUTDIR/NAME/router.key: a P-256 certificate signed by the CA with
# ADDRESS as subject alternative name (an IP address or a DNS name; the routers verify the
# name they connect to), usable as TLS server and client (mTLS), with the common name
# "dmplab-router" that the routers' access-control list recognizes. Copy ca.crt and NAME/* to
# /etc/dmplab/tls/ on that router's machine; keep ca.key offline. An existing CA in OUTDIR is
# reused, so routers can be added later.
set -euo pipefail

if [ $# -lt 2 ]; then
  sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
command -v openssl >/dev/null || { echo "make-certs: openssl not found" >&2; exit 1; }
out=$1
shift
mkdir -p "$out"
umask 077

if [ ! -f "$out/ca.key" ] || [ ! -f "$out/ca.crt" ]; then
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$out/ca.key" 2>/dev/null
  openssl req -x509 -new -key "$out/ca.key" -sha256 -days 825 -subj "/CN=dmplab lab CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out "$out/ca.crt" 2>/dev/null
fi

for spec in "$@"; do
  name=${spec%%=*}
  addr=${spec#*=}
  if [ -z "$name" ] || [ -z "$addr" ] || [ "$name" = "$spec" ]; then
    echo "make-certs: expected NAME=ADDRESS, got $spec" >&2
    exit 2
  fi
  if [[ $addr =~ ^[0-9.]+$ || $addr == *:* ]]; then san="IP:$addr"; else san="DNS:$addr"; fi
  dir="$out/$name"
  mkdir -p "$dir"
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$dir/router.key" 2>/dev/null
  ext=$(mktemp)
  printf '%s\n' "basicConstraints=critical,CA:FALSE" \
    "keyUsage=critical,digitalSignature,keyAgreement" \
    "extendedKeyUsage=serverAuth,clientAuth" "subjectAltName=$san,DNS:$name" >"$ext"
  openssl req -new -key "$dir/router.key" -subj "/CN=dmplab-router/OU=$name" 2>/dev/null |
    openssl x509 -req -CA "$out/ca.crt" -CAkey "$out/ca.key" -CAcreateserial -sha256 \
      -days 825 -extfile "$ext" -out "$dir/router.crt" 2>/dev/null
  rm -f "$ext"
  cp "$out/ca.crt" "$dir/ca.crt"
  echo "$dir/router.crt: CN=dmplab-router, $san"
done
