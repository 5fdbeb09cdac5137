#!/usr/bin/env bash
# Benchmark of xparam-skeletonize: runs it RUNS times (default 5) on every example mesh and on
# ../shared/data (TOSCA, if present) and prints, per mesh, the vertex count, the terminal count and
# the median wall-clock and CPU (user + system) times.
# Usage: scripts/bench-skeletonize.sh [--bin DIR] [--runs N] [--method mcf|levelset] [MESH...]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bin="${XPARAM_BIN_DIR:-$here/build/bin}"
runs=5
method=mcf
meshes=()
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --method) method="$2"; shift 2 ;;
    -h|--help) sed -n 2,5p "$0"; exit 0 ;;
    *) meshes+=("$1"); shift ;;
  esac
done
exe="$bin/xparam-skeletonize"
[ -x "$exe" ] || { echo "bench-skeletonize: $exe not found (build it or pass --bin)" >&2; exit 2; }
if [ ${#meshes[@]} -eq 0 ]; then
  for m in cow triceratops homer bull camel man diplodocus; do
    [ -f "$here/examples/data/$m.off" ] && meshes+=("$here/examples/data/$m.off")
  done
  for m in wolf0 wolf1 horse0 horse5 centaur0 cat0 dog0 david0 michael0 victoria0; do
    [ -f "$here/../shared/data/tosca/$m.off" ] && meshes+=("$here/../shared/data/tosca/$m.off")
  done
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
printf "%-14s %8s %9s %10s %10s\n" mesh vertices terminals "wall[s]" "cpu[s]"
for m in "${meshes[@]}"; do
  name="$(basename "$m")"
  walls=(); cpus=()
  for ((r = 0; r < runs; r++)); do
    /usr/bin/time -f "%e %U %S" -o "$tmp/time" "$exe" --mesh "$m" --out "$tmp/s.json" \
      --method "$method" -q
    read -r wall user sys < "$tmp/time"
    walls+=("$wall"); cpus+=("$(awk -v u="$user" -v s="$sys" 'BEGIN {print u + s}')")
  done
  median() { printf "%s\n" "$@" | sort -g | awk '{a[NR]=$1} END {m=(NR%2)?a[(NR+1)/2]:(a[NR/2]+a[NR/2+1])/2; printf "%.3f", m}'; }
  info="$(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d["mesh"]["vertices"], len(d["terminals"]))' "$tmp/s.json")"
  read -r nv nt <<< "$info"
  printf "%-14s %8s %9s %10s %10s\n" "$name" "$nv" "$nt" "$(median "${walls[@]}")" "$(median "${cpus[@]}")"
done
