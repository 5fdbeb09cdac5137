#!/usr/bin/env bash
# Fuzzes the mesh readers and the JSON readers with libFuzzer (clang, ASan + UBSan) for a bounded
# time, then prints the findings. Installs clang and libclang-rt-14-dev with apt-get when missing.
#
# Usage: scripts/fuzz.sh [SECONDS-PER-TARGET] [TARGET...]      (default: 60 s, every target)
#   targets: mesh_off mesh_obj mesh_ply mesh_stl json_skeleton json_parts json_match
#            json_embedding json_partmap json_smoothed json_map
# Environment: XPARAM_FUZZ_BUILD (default build-fuzz), XPARAM_FUZZ_JOBS (parallel fuzzing
# processes per target, default 1), XPARAM_FUZZ_RECORD=1 (copy every finding into
# tests/fuzz/regressions/<target>/, which tests/test_fuzz_regressions.cpp replays).
#
# Each target keeps a growing corpus in $XPARAM_FUZZ_BUILD/corpus/<target> (seeded from
# tests/fuzz/seeds/<target>) and writes crashing inputs to $XPARAM_FUZZ_BUILD/findings/<target>/.
# A finding is anything but success or InvalidInputError: a crash, a sanitizer report, another
# exception type, a timeout (10 s per input) or an out-of-memory (2 GB). Runs keep going after a
# finding (libFuzzer fork mode), so one run reports several. Exit status: 0 without findings,
# 1 with findings, 2 for a usage or build error.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
all_targets=(mesh_off mesh_obj mesh_ply mesh_stl json_skeleton json_parts json_match
             json_embedding json_partmap json_smoothed json_map)
secs=60
if [ $# -gt 0 ]; then
  case "$1" in
    -h|--help) sed -n 2,18p "$0"; exit 0 ;;
    *[!0-9]*) ;;
    *) secs="$1"; shift ;;
  esac
fi
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all_targets[@]}")
for t in "${targets[@]}"; do
  [[ " ${all_targets[*]} " == *" $t "* ]] || { echo "fuzz: unknown target '$t'" >&2; exit 2; }
done
build="${XPARAM_FUZZ_BUILD:-$root/build-fuzz}"
jobs="${XPARAM_FUZZ_JOBS:-1}"

# --- what the fuzz build needs, installed only when missing --------------------------------------
missing=()
for p in clang libclang-rt-14-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "fuzz: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" != 0 ] && SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
bash "$root/scripts/install-deps.sh" >/dev/null

# --- build ------------------------------------------------------------------------------------------
cmake -S "$root/tests/fuzz" -B "$build" -DCMAKE_CXX_COMPILER=clang++ >/dev/null
if ! cmake --build "$build" -j2 --target $(printf 'fuzz_%s ' "${targets[@]}") >"$build/build.log" 2>&1
then
  tail -n 30 "$build/build.log" >&2
  echo "fuzz: build failed (full log: $build/build.log)" >&2
  exit 2
fi

# --- fuzz -------------------------------------------------------------------------------------------
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}"
summary=()
total_findings=0
for t in "${targets[@]}"; do
  corpus="$build/corpus/$t"
  findings="$build/findings/$t"
  rm -rf "$findings"
  mkdir -p "$corpus" "$findings"
  seed_dirs=()
  [ -d "$root/tests/fuzz/seeds/$t" ] && seed_dirs=("$root/tests/fuzz/seeds/$t")
  case "$t" in
    mesh_*) dict="$root/tests/fuzz/mesh.dict" ;;
    *) dict="$root/tests/fuzz/json.dict" ;;
  esac
  dict_arg=()
  [ -f "$dict" ] && dict_arg=("-dict=$dict")
  log="$build/fuzz-$t.log"
  echo "fuzz: $t for ${secs}s ..."
  # Fork mode keeps fuzzing after a crash, a timeout or an out-of-memory and records each.
  "$build/fuzz_$t" -fork="$jobs" -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
    -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -max_len=131072 \
    -artifact_prefix="$findings/" "${dict_arg[@]}" -print_final_stats=1 "$corpus" "${seed_dirs[@]}" \
    >"$log" 2>&1 || true
  after="$(find "$findings" -type f | wc -l)"
  execs="$(grep -oE 'stat::number_of_executed_units: *[0-9]+|#[0-9]+' "$log" | tail -n 1 | grep -oE '[0-9]+' || echo '?')"
  summary+=("$(printf '%-15s %10s execs %6s corpus files %4s findings' "$t" "$execs" \
    "$(find "$corpus" -type f | wc -l)" "$after")")
  total_findings=$((total_findings + after))
done

echo
echo "== fuzz summary (${secs}s per target) =="
printf '%s\n' "${summary[@]}"

# --- findings: re-run each once, print its first diagnostic line, group alike ones ------------------
if [ "$total_findings" -gt 0 ]; then
  echo
  echo "== findings (input file: first diagnostic) =="
  groups="$build/findings/groups.tsv"
  : > "$groups"
  for t in "${targets[@]}"; do
    for f in "$build/findings/$t"/*; do
      [ -f "$f" ] || continue
      rerun="$(timeout 60 "$build/fuzz_$t" -timeout=10 -rss_limit_mb=2048 "$f" 2>&1 || true)"
      why="$(grep -a -m 1 -E 'xparam-fuzz:|runtime error:|ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)' \
        <<<"$rerun" || true)"
      [ -n "$why" ] || why="(does not reproduce in a single run)"
      # Where (first frame in our code) helps to tell crashes in different places apart.
      where="$(grep -a -m 1 -oE 'in xparam::[^ (]+|/work/[^ ]*common/[a-z_]+\.(cpp|h):[0-9]+' <<<"$rerun" || true)"
      known=""
      [ -f "$root/tests/fuzz/regressions/$t/$(basename "$f")" ] && known=" (already in tests/fuzz/regressions)"
      echo "$t  $f$known"
      echo "    $why${where:+  [$where]}"
      norm="$(sed -E "s/==[0-9]+==//; s/'[^']*'/'...'/g; s/0x[0-9a-f]+/0x.../g; s/[0-9]+ bytes/N bytes/; s/timeout after [0-9]+/timeout after N/" <<<"$why")"
      printf '%s\t%s\t%s\n' "$t" "$norm${where:+  [$where]}" "$f" >> "$groups"
      if [ "${XPARAM_FUZZ_RECORD:-0}" = 1 ]; then
        mkdir -p "$root/tests/fuzz/regressions/$t"
        cp -n "$f" "$root/tests/fuzz/regressions/$t/$(basename "$f")"
      fi
    done
  done
  echo
  echo "== distinct findings (count, target, diagnostic, one example) =="
  sort -t $'\t' -k1,2 "$groups" | awk -F '\t' '
    { key = $1 "\t" $2; if (!(key in n)) { order[++k] = key; ex[key] = $3 } n[key]++ }
    END { for (i = 1; i <= k; i++) { split(order[i], a, "\t");
            printf "%4d  %-14s %s\n        e.g. %s\n", n[order[i]], a[1], a[2], ex[order[i]] } }'
  echo
  echo "Reproduce one: $build/fuzz_<target> <file>   (logs: $build/fuzz-<target>.log)"
  exit 1
fi
echo "fuzz: no findings"
