#!/usr/bin/env bash
# Benchmark of xparam-relax (and xparam-embed). For every mesh pair, the upstream stages
# (skeletonize, skelmatch, segment) and embed run once; then embed and relax each run RUNS times
# (default 5). Prints per pair: vertex counts, part pairs, the largest part (source local
# vertices), the median wall-clock and CPU (user + system) times of embed and of relax, and
# the largest peak resident memory (MB) of each over the runs; then the load average (other
# jobs on the machine inflate the wall times).
# Usage: scripts/bench-relax.sh [--bin DIR] [--runs N] [--threads T] [--solver S] [--keep DIR]
#                               [SRC.off:TGT.off ...]
# Default pairs: examples cow:bull, TOSCA wolf0:wolf1, centaur0:centaur1, horse0:horse5 (when
# present). Extra relax flags can be passed in RELAX_FLAGS, e.g. RELAX_FLAGS="--max-iterations 100
# --patience 1000" to time a fixed 100-iteration loop.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bin="${XPARAM_BIN_DIR:-$here/build/bin}"
runs=5
threads=2
solver=""
keep=""
pairs=()
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --solver) solver="$2"; shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    -h|--help) sed -n 2,13p "$0"; exit 0 ;;
    *) pairs+=("$1"); shift ;;
  esac
done
for s in skeletonize skelmatch segment embed relax; do
  [ -x "$bin/xparam-$s" ] || { echo "bench-relax: $bin/xparam-$s not found (build it or pass --bin)" >&2; exit 2; }
done
if [ ${#pairs[@]} -eq 0 ]; then
  ex="$here/examples/data"; to="$here/../shared/data/tosca"
  [ -f "$ex/cow.off" ] && [ -f "$ex/bull.off" ] && pairs+=("$ex/cow.off:$ex/bull.off")
  for p in wolf0:wolf1 centaur0:centaur1 horse0:horse5; do
    a="${p%%:*}"; b="${p##*:}"
    [ -f "$to/$a.off" ] && [ -f "$to/$b.off" ] && pairs+=("$to/$a.off:$to/$b.off")
  done
fi
if [ -n "$keep" ]; then work="$keep"; mkdir -p "$work"; else
  work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT; fi
solver_flag=()
[ -n "$solver" ] && solver_flag=(--solver "$solver")
median() { printf "%s\n" "$@" | sort -g | awk '{a[NR]=$1} END {m=(NR%2)?a[(NR+1)/2]:(a[NR/2]+a[NR/2+1])/2; printf "%.3f", m}'; }
# Runs a command RUNS times; sets WALL and CPU to the medians, RSS to the largest peak [MB].
timed() {
  local walls=() cpus=() wall user sys rss
  RSS=0
  for ((r = 0; r < runs; r++)); do
    /usr/bin/time -f "%e %U %S %M" -o "$work/.time" "$@"
    read -r wall user sys rss < "$work/.time"
    walls+=("$wall"); cpus+=("$(awk -v u="$user" -v s="$sys" 'BEGIN {print u + s}')")
    RSS="$(awk -v a="$RSS" -v b="$rss" 'BEGIN {b /= 1024; print (b > a ? int(b + 0.5) : a)}')"
  done
  WALL="$(median "${walls[@]}")"; CPU="$(median "${cpus[@]}")"
}
printf "%-22s %8s %8s %6s %9s %10s %10s %9s %10s %10s %9s\n" pair src_v tgt_v parts max_part \
  "embed[s]" "embed_cpu" "embed_MB" "relax[s]" "relax_cpu" "relax_MB"
for pair in "${pairs[@]}"; do
  S="${pair%%:*}"; T="${pair##*:}"
  name="$(basename "${S%.*}")-$(basename "${T%.*}")"
  d="$work/$name"; mkdir -p "$d"
  q=(-q)
  [ -s "$d/s.skel.json" ] || "$bin/xparam-skeletonize" "${q[@]}" --mesh "$S" --out "$d/s.skel.json"
  [ -s "$d/t.skel.json" ] || "$bin/xparam-skeletonize" "${q[@]}" --mesh "$T" --out "$d/t.skel.json"
  [ -s "$d/match.json" ] || "$bin/xparam-skelmatch" "${q[@]}" --source "$d/s.skel.json" \
    --target "$d/t.skel.json" --source-mesh "$S" --target-mesh "$T" --out "$d/match.json"
  [ -s "$d/parts.json" ] || "$bin/xparam-segment" "${q[@]}" --source-mesh "$S" --target-mesh "$T" \
    --source-skel "$d/s.skel.json" --target-skel "$d/t.skel.json" --match "$d/match.json" \
    --out "$d/parts.json"
  timed "$bin/xparam-embed" "${q[@]}" --threads "$threads" --parts "$d/parts.json" \
    --source-mesh "$S" --target-mesh "$T" --out "$d/embed.json"
  ew="$WALL"; ec="$CPU"; em="$RSS"
  # shellcheck disable=SC2086
  timed "$bin/xparam-relax" "${q[@]}" --threads "$threads" "${solver_flag[@]}" ${RELAX_FLAGS:-} \
    --embedding "$d/embed.json" --parts "$d/parts.json" --source-skel "$d/s.skel.json" \
    --target-skel "$d/t.skel.json" --match "$d/match.json" --source-mesh "$S" --target-mesh "$T" \
    --out "$d/relaxed.json"
  info="$(python3 -c '
import json, sys
e = json.load(open(sys.argv[1]))
print(e["source_mesh"]["vertices"], e["target_mesh"]["vertices"], len(e["parts"]),
      max(len(p["source"]["vertices"]) for p in e["parts"]))' "$d/embed.json")"
  read -r sv tv np mp <<< "$info"
  printf "%-22s %8s %8s %6s %9s %10s %10s %9s %10s %10s %9s\n" "$name" "$sv" "$tv" "$np" "$mp" \
    "$ew" "$ec" "$em" "$WALL" "$CPU" "$RSS"
done
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg) ($(nproc) cores)"
