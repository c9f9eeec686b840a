#!/usr/bin/env bash
# No non-test source file over 800 lines unless its module doc says why it is one unit
# (a `//!` line containing "one unit"). Test files (tests/, tests.rs, *_tests.rs) are exempt.
set -euo pipefail
cd "$(dirname "$0")/.."
status=0
while IFS= read -r file; do
  lines=$(wc -l <"$file")
  if [ "$lines" -gt 800 ] && ! grep -q '^//!.*one unit' "$file"; then
    echo "$file: $lines lines (over 800, and its module doc does not say why it is one unit)"
    status=1
  fi
done < <(git ls-files '*.rs' | grep -Ev '(^|/)tests/|(^|/)tests\.rs$|_tests\.rs$')
exit $status
