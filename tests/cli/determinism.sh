#!/usr/bin/env bash
# The whole pipeline run twice (once with -j2) gives byte-identical outputs.
set -u
root="${XPARAM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}"
bin="${XPARAM_BIN_DIR:-$root/build/bin}"
src="$root/examples/data/cow.off"; tgt="$root/examples/data/bull.off"
[ -f "$src" ] || { echo "skip: examples not fetched"; exit 0; }
t="$(mktemp -d)"
trap 'rm -rf "$t"' EXIT
# Both runs write to the same folder (paths are recorded in provenance, and hashes of files
# that record paths cascade downstream); the first run's files are moved aside.
make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$tgt" OUT="$t/run" BIN="$bin" pipeline evaluate >/dev/null 2>&1 || { echo "FAIL: run a"; exit 1; }
mv "$t/run" "$t/a"
make -s -j2 -f "$root/Makefile.pipeline" SRC="$src" TGT="$tgt" OUT="$t/run" BIN="$bin" pipeline evaluate >/dev/null 2>&1 || { echo "FAIL: run b"; exit 1; }
mv "$t/run" "$t/b"
fail=0; n=0
for f in $(cd "$t/a" && ls *.json *.ply); do
  n=$((n+1))
  if cmp -s "$t/a/$f" "$t/b/$f"; then echo "ok: $f identical"
  else echo "FAIL: $f differs between runs"; fail=$((fail+1)); fi
done
echo "determinism: $((n - fail)) passed, $fail failed"
[ $fail = 0 ]
