#!/usr/bin/env bash
# Replaces every password of a dmplab configuration directory by a fresh random one, in place:
#
#   deploy/passwords.sh ETCDIR
#
# ETCDIR is laid out like /etc/dmplab (deploy/README.md): `passwords` (the routers' usrpwd
# dictionary, `user:password` per line), `router.json5` (the router's own password, used on
# links to other routers) and `config/<role>.json5` (each role's user and password). Run it on
# one copy, then give every machine the same `passwords` and `router.json5` and the role
# configs it runs. Files stay readable by their owner only.
set -euo pipefail
dir=${1:?usage: deploy/passwords.sh ETCDIR}
dict="$dir/passwords"
[ -f "$dict" ] || { echo "passwords.sh: no $dict" >&2; exit 1; }
umask 077

random() { head -c 18 /dev/urandom | base64 | tr -d '/+='; }
new=$(mktemp)
while IFS=: read -r user _; do
  [ -n "$user" ] || continue
  pw=$(random)
  echo "$user:$pw" >>"$new"
  if [ "$user" = router ]; then
    [ -f "$dir/router.json5" ] &&
      sed -i "s|^\(\s*password: \"\)[^\"]*\"|\1$pw\"|" "$dir/router.json5"
  else
    for f in "$dir"/config/*.json5; do
      [ -f "$f" ] && sed -i "s|\(user: \"$user\", password: \"\)[^\"]*\"|\1$pw\"|" "$f"
    done
  fi
done <"$dict"
mv "$new" "$dict"
chmod 600 "$dict" "$dir"/config/*.json5 2>/dev/null || true
[ -f "$dir/router.json5" ] && chmod 600 "$dir/router.json5"
echo "new passwords written to $dict and the configs beside it"
