#!/usr/bin/env bash
# Integration test of Makefile.pipeline's DAG with stand-in stage executables (shell scripts
# that record their call and write their outputs): rebuild rules, parameter stamps, swapping,
# parallel runs, failures leaving nothing behind, missing stages reported.
set -u
root="${XPARAM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}"
t="$(mktemp -d)"
trap 'rm -rf "$t"' EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }

mkdir -p "$t/bin"
cat > "$t/bin/stage" <<'S'
#!/usr/bin/env bash
name="$(basename "$0")"
echo "$name" >> "$LOG"
[ "$name" = "${FAIL_STAGE:-}" ] && { echo partial > "$OUTPREFIX.partial"; exit 1; }
while [ $# -gt 0 ]; do
  case "$1" in
    --out|--ply*|--source-ply|--target-ply) echo "$name $*" > "$2"; shift 2;;
    *) shift;;
  esac
done
S
chmod +x "$t/bin/stage"
for s in skeletonize skelmatch segment embed relax smooth reproject; do ln -s "$t/bin/stage" "$t/bin/$s"; done
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' > "$t/a.off"
cp "$t/a.off" "$t/b.off"
export LOG="$t/log"
vars=(SRC="$t/a.off" TGT="$t/b.off" OUT="$t/out")
for s in skeletonize skelmatch segment embed relax smooth reproject; do
  vars+=("$(echo $s | tr a-z A-Z)=$t/bin/$s")
done
mk() { make --no-print-directory -s -f "$root/Makefile.pipeline" "${vars[@]}" "$@" >"$t/make.out" 2>&1; }

: > "$LOG"; mk -j2 pipeline; rc=$?
check "first run succeeds" "[ $rc = 0 ]"
check "map.json produced" "[ -s $t/out/map.json ]"
check "all seven stages ran (skeletonize twice)" "[ \$(wc -l < $LOG) = 8 ]"
for f in source.skel.json target.skel.json match.json parts.json embed.json relaxed.json smoothed.json map.json; do
  check "intermediate $f exists" "[ -s $t/out/$f ]"
done

: > "$LOG"; mk pipeline
check "second run re-runs nothing" "[ ! -s $LOG ]"

: > "$LOG"; mk pipeline SEGMENT_ARGS="--overlap 3"
check "segment args change re-runs segment" "grep -qx segment $LOG"
check "... and everything downstream" "grep -qx embed $LOG && grep -qx relax $LOG && grep -qx smooth $LOG && grep -qx reproject $LOG"
check "... but not upstream" "! grep -qx skeletonize $LOG && ! grep -qx skelmatch $LOG"
check "segment received the flag" "grep -q -- '--overlap 3' $t/out/parts.json"

: > "$LOG"; mk pipeline SEGMENT_ARGS="--overlap 3"
check "same args again re-run nothing" "[ ! -s $LOG ]"

echo '{"x": 1}' > "$t/relax.json"
: > "$LOG"; mk pipeline SEGMENT_ARGS="--overlap 3" RELAX_PARAMS="$t/relax.json"
check "params file re-runs relax and downstream only" "grep -qx relax $LOG && ! grep -qx embed $LOG && ! grep -qx segment $LOG"
echo '{"x": 2}' > "$t/relax.json"
: > "$LOG"; mk pipeline SEGMENT_ARGS="--overlap 3" RELAX_PARAMS="$t/relax.json"
check "editing the params file re-runs relax" "grep -qx relax $LOG"

rm -f "$t/out/map.json" "$t/out/smoothed.json"
: > "$LOG"; OUTPREFIX="$t/out/x" FAIL_STAGE=smooth mk pipeline SEGMENT_ARGS="--overlap 3" RELAX_PARAMS="$t/relax.json"; rc=$?
check "failing stage makes make fail" "[ $rc != 0 ]"
check "failing stage leaves no output" "[ ! -e $t/out/smoothed.json ] && [ ! -e $t/out/map.json ]"

: > "$LOG"; mk pipeline SEGMENT_ARGS="--overlap 3" RELAX_PARAMS="$t/relax.json"; rc=$?
check "re-run after failure completes" "[ $rc = 0 ] && [ -s $t/out/map.json ] && grep -qx smooth $LOG && ! grep -qx relax $LOG"

mk pipeline SMOOTH="$t/bin/nonexistent" SEGMENT_ARGS="--overlap 3" RELAX_PARAMS="$t/relax.json"; rc=$?
check "missing stage executable is an error" "[ $rc != 0 ] && grep -q 'does not exist' $t/make.out"

exit $fail
