#!/usr/bin/env bash
# Builds the stage executables with AddressSanitizer + UndefinedBehaviorSanitizer
# (-DXPARAM_SANITIZE=ON) and runs the default example (cow -> bull) through the whole pipeline
# and evaluate. Fails on any sanitizer report (leaks included). Prints the build and run times.
#
# Usage: scripts/sanitize.sh [--build-type TYPE] [--keep]
#   --build-type  CMake build type of the sanitized build (default RelWithDebInfo: -O2 -g; Debug
#                 builds a little faster but the pipeline then runs several times slower)
#   --keep        keep the output folder (default: removed when clean)
# Environment: XPARAM_ASAN_BUILD (default build-asan), SRC / TGT (default the cow -> bull example).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${XPARAM_ASAN_BUILD:-$root/build-asan}"
type=RelWithDebInfo
keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --build-type) type="$2"; shift 2 ;;
    --keep) keep=1; shift ;;
    -h|--help) sed -n 2,10p "$0"; exit 0 ;;
    *) echo "sanitize: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

bash "$root/scripts/install-deps.sh" >/dev/null
[ -f "$root/examples/data/cow.off" ] || bash "$root/scripts/fetch-examples.sh"
src="${SRC:-$root/examples/data/cow.off}"
tgt="${TGT:-$root/examples/data/bull.off}"

stages=(skeletonize skelmatch segment embed relax smooth reproject evaluate)
t0=$(date +%s.%N)
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE="$type" -DXPARAM_SANITIZE=ON \
  -DXPARAM_BUILD_TESTS=OFF >/dev/null
if ! cmake --build "$build" -j2 --target $(printf 'xparam-%s ' "${stages[@]}") \
  >"$build/sanitize-build.log" 2>&1; then
  tail -n 30 "$build/sanitize-build.log" >&2
  echo "sanitize: build failed (full log: $build/sanitize-build.log)" >&2
  exit 2
fi
t1=$(date +%s.%N)

out="$(mktemp -d "${TMPDIR:-/tmp}/xparam-sanitize.XXXXXX")"
reports="$out/sanitizer-reports"
mkdir -p "$reports"
# Reports go to files as well as stderr, so one in any process is found even if its exit code
# were lost.
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:log_path=$reports/asan"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$reports/ubsan"
export LSAN_OPTIONS="${LSAN_OPTIONS:-}"
status=0
make -f "$root/Makefile.pipeline" BIN="$build/bin" OUT="$out" SRC="$src" TGT="$tgt" V=1 \
  pipeline evaluate >"$out/pipeline.log" 2>&1 || status=$?
t2=$(date +%s.%N)

found="$(find "$reports" -type f | sort)"
build_s=$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.0f", b - a}')
run_s=$(awk -v a="$t1" -v b="$t2" 'BEGIN {printf "%.0f", b - a}')
echo "sanitize: build ($type, ASan+UBSan) ${build_s}s, pipeline + evaluate ${run_s}s, total $((build_s + run_s))s ($(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg))"
if [ -n "$found" ]; then
  echo "sanitize: FAILED: sanitizer reports:" >&2
  for f in $found; do
    echo "--- $f" >&2
    head -n 60 "$f" >&2
  done
  echo "sanitize: outputs and logs kept in $out" >&2
  exit 1
fi
if [ "$status" != 0 ]; then
  tail -n 30 "$out/pipeline.log" >&2
  echo "sanitize: FAILED: the pipeline exited with $status (log: $out/pipeline.log)" >&2
  exit 1
fi
echo "sanitize: clean (no AddressSanitizer, LeakSanitizer or UndefinedBehaviorSanitizer report)"
if [ "$keep" = 1 ]; then echo "sanitize: outputs in $out"; else rm -rf "$out"; fi
