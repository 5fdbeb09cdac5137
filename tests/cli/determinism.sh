#!/usr/bin/env bash
# The whole pipeline run twice (once with -j2) gives byte-identical outputs.
set -u
root="${XPARAM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}"
bin="${XPARAM_BIN_DIR:-$root/build/bin}"
src="$root/examples/data/cow.off"; tgt="$root/examples/data/bull.off"
[ -f "$src" ] || { echo "skip: examples not fetched"; exit 0; }
t="$(mktemp -d)"
trap 'rm -rf "$t"' EXIT
make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$tgt" OUT="$t/a" BIN="$bin" pipeline evaluate >/dev/null 2>&1 || { echo "FAIL: run a"; exit 1; }
make -s -j2 -f "$root/Makefile.pipeline" SRC="$src" TGT="$tgt" OUT="$t/b" BIN="$bin" pipeline evaluate >/dev/null 2>&1 || { echo "FAIL: run b"; exit 1; }
fail=0; n=0
for f in $(cd "$t/a" && ls *.json *.ply); do
  n=$((n+1))
  # Output paths differ between the two runs (they are recorded in provenance): compare with the
  # folder name replaced.
  if cmp -s <(sed "s#$t/a#OUT#g" "$t/a/$f") <(sed "s#$t/b#OUT#g" "$t/b/$f"); then echo "ok: $f identical"
  else echo "FAIL: $f differs between runs"; fail=$((fail+1)); fi
done
echo "determinism: $((n - fail)) passed, $fail failed"
[ $fail = 0 ]
