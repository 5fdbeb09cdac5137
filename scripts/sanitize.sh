#!/usr/bin/env bash
# Builds the stage executables with AddressSanitizer + UndefinedBehaviorSanitizer
# (-DXPARAM_SANITIZE=ON) and runs the default example (cow -> bull) through the whole pipeline
# and evaluate. Fails on any sanitizer report (leaks included). Prints the build and run times.
#
# Usage: scripts/sanitize.sh [--build-type TYPE] [--flags FLAGS] [--jobs N] [--keep]
#   --build-type  CMake build type of the sanitized build (default RelWithDebInfo)
#   --flags       its compiler flags (CMAKE_CXX_FLAGS_<TYPE>; default "-O1 -g1 -DNDEBUG": half
#                 the compile time of -O2 -g under the sanitizers, the pipeline runs about as
#                 fast, and reports still have file:line; "" keeps CMake's defaults for TYPE)
#   --jobs        parallel compile jobs (default 2)
#   --keep        keep the output folder (default: removed when clean)
# Environment: XPARAM_ASAN_BUILD (default build-asan), SRC / TGT (default the cow -> bull example).
# Part of scripts/test.sh (the CI command). On 2 cores the build dominates: see the timing line.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${XPARAM_ASAN_BUILD:-$root/build-asan}"
type=RelWithDebInfo
flags="-O1 -g1 -DNDEBUG"
jobs=2
keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --build-type) type="$2"; shift 2 ;;
    --flags) flags="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --keep) keep=1; shift ;;
    -h|--help) sed -n 2,15p "$0"; exit 0 ;;
    *) echo "sanitize: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
flags_var="CMAKE_CXX_FLAGS_$(tr '[:lower:]' '[:upper:]' <<<"$type")"
flag_args=("-U$flags_var")  # "": back to CMake's default for the type
[ -n "$flags" ] && flag_args=("-D$flags_var=$flags")
# CPU seconds (user + sys) of this shell's finished children so far: the builtin times, run in
# this shell (a $(...) subshell would start from zero), read back from a file.
cpu_file="$(mktemp "${TMPDIR:-/tmp}/xparam-sanitize-cpu.XXXXXX")"
trap 'rm -f "$cpu_file"' EXIT
cpu_seconds() {
  times > "$cpu_file"
  cpu=$(tail -n 1 "$cpu_file" | awk '{ s = 0; for (i = 1; i <= 2; i++) { split($i, a, "m");
    s += a[1] * 60 + a[2] } printf "%.0f", s }')
}

bash "$root/scripts/install-deps.sh" >/dev/null
[ -f "$root/examples/data/cow.off" ] || bash "$root/scripts/fetch-examples.sh"
src="${SRC:-$root/examples/data/cow.off}"
tgt="${TGT:-$root/examples/data/bull.off}"

stages=(skeletonize skelmatch segment embed relax smooth reproject evaluate)
t0=$(date +%s.%N)
cpu_seconds; c0=$cpu
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE="$type" "${flag_args[@]}" -DXPARAM_SANITIZE=ON \
  -DXPARAM_BUILD_TESTS=OFF >/dev/null
if ! cmake --build "$build" -j"$jobs" --target $(printf 'xparam-%s ' "${stages[@]}") \
  >"$build/sanitize-build.log" 2>&1; then
  tail -n 30 "$build/sanitize-build.log" >&2
  echo "sanitize: build failed (full log: $build/sanitize-build.log)" >&2
  exit 2
fi
t1=$(date +%s.%N)
cpu_seconds; c1=$cpu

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
cpu_seconds; c2=$cpu

found="$(find "$reports" -type f | sort)"
build_s=$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.0f", b - a}')
run_s=$(awk -v a="$t1" -v b="$t2" 'BEGIN {printf "%.0f", b - a}')
echo "sanitize: build ($type${flags:+ $flags}, ASan+UBSan, -j$jobs) ${build_s}s wall / $((c1 - c0))s CPU, pipeline + evaluate ${run_s}s wall / $((c2 - c1))s CPU, total $((build_s + run_s))s ($(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg))"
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
