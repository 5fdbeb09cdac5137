#!/usr/bin/env bash
# Integration test of Makefile.pipeline's batch target with stand-in stage executables (as in
# makefile_dag.sh): three pairs, one of which fails; the others complete, summary.md lists all
# three with the failure, make exits non-zero, pairs run in parallel under -j2 without exceeding
# two jobs, a re-run after the fix re-runs only the failed pair, and bad pair files are refused.
set -u
root="${XPARAM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}"
t="$(mktemp -d)"
trap 'rm -rf "$t"' EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
command -v python3 >/dev/null || { echo "FAIL: python3 not found (needed by scripts/batch-summary.py)"; exit 1; }

# Stand-in stages: record the call, fail on a mesh containing '# broken', write every output.
# Each call holds a file in $t/running for a moment so the test can see what ran concurrently.
mkdir -p "$t/bin" "$t/running"
cat > "$t/bin/stage" <<'S'
#!/usr/bin/env bash
name="$(basename "$0")"; name="${name#xparam-}"
out=""; gt=""; args=("$@")
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2;;
    --ground-truth) gt="$2"; shift 2;;
    *) shift;;
  esac
done
pair="$(basename "$(dirname "$out")")"
echo "$pair $name" >> "$LOG"
echo "$pair" > "$RUNNING/$$"
cat "$RUNNING"/* 2>/dev/null | sort -u | wc -l >> "$RUNNING.pairs"
ls "$RUNNING" | wc -l >> "$RUNNING.jobs"
sleep 0.2
rm -f "$RUNNING/$$"
for a in "${args[@]}"; do
  if [ -f "$a" ] && grep -q '^# broken' "$a"; then
    echo "xparam-$name: error: $a: broken stand-in mesh" >&2; exit 3
  fi
done
set -- "${args[@]}"
while [ $# -gt 0 ]; do
  case "$1" in
    --out|--ply*|--source-ply|--target-ply) [ "$1" = --out ] && [ "$name" = evaluate ] || echo "$name $*" > "$2"; shift 2;;
    *) shift;;
  esac
done
if [ "$name" = evaluate ]; then
  if [ -n "$gt" ]; then g=', "ground_truth": {"mean": 0.0125, "median": 0.01, "p95": 0.03}'; else g=""; fi
  echo "{\"schema\": \"xparam.metrics/1\", \"source_vertices\": 3, \"coverage\": 0.75, \"flipped_count\": 1, \"flipped_fraction\": 0.5$g}" > "$out"
fi
S
chmod +x "$t/bin/stage"
for s in skeletonize skelmatch segment embed relax smooth reproject evaluate; do
  ln -s "$t/bin/stage" "$t/bin/xparam-$s"
done
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' > "$t/a.off"
cp "$t/a.off" "$t/b.off"
{ printf '# broken\n'; cat "$t/a.off"; } > "$t/c.off"
echo identity > "$t/gt.txt"
cat > "$t/pairs.txt" <<EOF
# name source target [ground_truth]
alpha  $t/a.off $t/b.off

beta   $t/a.off $t/c.off   # the target makes every stage fail
gamma  $t/b.off $t/a.off $t/gt.txt
EOF
export LOG="$t/log" RUNNING="$t/running"
mk() { make --no-print-directory -f "$root/Makefile.pipeline" BIN="$t/bin" "$@" >"$t/make.out" 2>&1; }

: > "$LOG"; mk batch PAIRS="$t/pairs.txt" BATCH_OUT="$t/batch" -j2; rc=$?
check "make batch exits non-zero when a pair fails (rc=$rc)" "[ $rc != 0 ]"
for p in alpha gamma; do
  check "pair $p completed despite beta failing: $t/batch/$p/metrics.json exists" "[ -s $t/batch/$p/metrics.json ]"
  check "pair $p ran the whole pipeline: map.json exists" "[ -s $t/batch/$p/map.json ]"
  check "pair $p has status ok" "[ \"\$(cat $t/batch/$p/status 2>/dev/null)\" = ok ]"
done
check "pair beta has status failed" "[ \"\$(cat $t/batch/beta/status 2>/dev/null)\" = failed ]"
check "pair beta left no metrics.json" "[ ! -e $t/batch/beta/metrics.json ]"
check "pair beta's log has the stage error" "grep -q 'broken stand-in mesh' $t/batch/beta/make.log"
check "make output names the failed pair" "grep -q 'beta: FAILED' $t/make.out"
sum="$t/batch/summary.md"
check "summary.md written although a pair failed" "[ -s $sum ]"
check "summary has a header row" "grep -q '^| pair | source vertices | coverage | flipped | flipped fraction | gt mean | gt median | gt p95 | status |$' $sum"
check "summary row for alpha: 3 vertices, coverage, flips, no ground truth, ok" \
  "grep -qx '| alpha | 3 | 0.7500 | 1 | 0.5000 | — | — | — | ok |' $sum"
check "summary row for gamma carries the ground-truth mean/median/p95" \
  "grep -qx '| gamma | 3 | 0.7500 | 1 | 0.5000 | 0.0125 | 0.0100 | 0.0300 | ok |' $sum"
check "summary row for beta is marked failed" "grep -qE '^\\| beta \\|.*\\| failed \\|$' $sum"
check "summary lists beta's failure with its error" "grep -q 'beta.*broken stand-in mesh' $sum"
check "summary rows follow the pairs file order" \
  "[ \"\$(grep -oE '^\\| (alpha|beta|gamma) ' $sum | tr -d '| ' | tr '\n' ' ')\" = 'alpha beta gamma ' ]"
check "ground truth passed only to gamma's evaluate" \
  "grep -q -- '--ground-truth' $t/batch/gamma/make.log && ! grep -q -- '--ground-truth' $t/batch/alpha/make.log"
check "two pairs ran at the same time under -j2" "[ \"\$(sort -n $RUNNING.pairs | tail -1)\" -ge 2 ]"
check "never more than two stage jobs at once under -j2" "[ \"\$(sort -n $RUNNING.jobs | tail -1)\" -le 2 ]"
check "every pair has its own stamps" "[ -f $t/batch/alpha/.stamps/segment ] && [ -f $t/batch/gamma/.stamps/segment ]"
[ $fail = 0 ] || { echo "--- make output:"; cat "$t/make.out"; }

# Fix beta and re-run: only beta's stages run, everything is ok, make succeeds.
cp "$t/a.off" "$t/c.off"
: > "$LOG"; mk batch PAIRS="$t/pairs.txt" BATCH_OUT="$t/batch" -j2; rc=$?
check "re-run after fixing beta succeeds (rc=$rc)" "[ $rc = 0 ]"
check "re-run ran beta's stages" "grep -q '^beta skeletonize' $LOG && grep -q '^beta evaluate' $LOG"
check "re-run did not re-run the pairs that were done" "! grep -qE '^(alpha|gamma) ' $LOG"
check "summary now has beta ok" "grep -qE '^\\| beta \\| 3 \\|.*\\| ok \\|$' $sum && ! grep -q '| failed |' $sum"

# Serial run (no -j): the same result.
mk batch PAIRS="$t/pairs.txt" BATCH_OUT="$t/serial"; rc=$?
check "serial batch succeeds (rc=$rc)" "[ $rc = 0 ] && [ -s $t/serial/alpha/metrics.json ] && [ -s $t/serial/summary.md ]"

# Refused inputs.
mk batch BATCH_OUT="$t/none"; rc=$?
check "batch without PAIRS is a usage error naming PAIRS" "[ $rc != 0 ] && grep -q 'PAIRS=' $t/make.out"
mk batch PAIRS="$t/missing.txt" BATCH_OUT="$t/none"; rc=$?
check "missing pairs file is reported" "[ $rc != 0 ] && grep -q 'does not exist' $t/make.out"
printf 'alpha %s\n' "$t/a.off" > "$t/bad.txt"
mk batch PAIRS="$t/bad.txt" BATCH_OUT="$t/none"; rc=$?
check "a line with too few fields is reported with its number" "[ $rc != 0 ] && grep -q 'line 1' $t/make.out"
printf 'x %s %s\nx %s %s\n' "$t/a.off" "$t/b.off" "$t/b.off" "$t/a.off" > "$t/dup.txt"
mk batch PAIRS="$t/dup.txt" BATCH_OUT="$t/none"; rc=$?
check "duplicate pair names are refused" "[ $rc != 0 ] && grep -q 'duplicate' $t/make.out"
check "refused pair files ran nothing" "[ ! -e $t/none ]"

exit $fail
