#!/usr/bin/env bash
# Accuracy on the development pairs with ground truth (../shared/data), default parameters.
# The target mesh of every pair is shuffled (vertex and face order) and moved by a random rigid
# motion and scale (seeded) before the run, and its ground truth follows the permutation, so
# vertex order cannot leak the answer. Prints a Markdown table; writes out/accuracy/table.md.
# usage: scripts/accuracy.sh [--seed K] [pair ...]   pairs: wolf horse cat5k catlion lioncat
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
data="${XPARAM_SHARED_DATA:-$root/../shared/data}"
seed=7
if [ "${1:-}" = "--seed" ]; then seed="$2"; shift 2; fi
pairs=("$@")
[ ${#pairs[@]} -eq 0 ] && pairs=(wolf horse cat5k catlion lioncat)
[ -d "$data" ] || { echo "accuracy: error: $data not found" >&2; exit 3; }
base="${XPARAM_ACCURACY_OUT:-$root/out/accuracy}"
mkdir -p "$base"
[ "${XPARAM_NO_BUILD:-0}" = 1 ] || make -s -f "$root/Makefile.pipeline" build >/dev/null

seq_vts() { seq 1 "$1"; }
nverts() { awk '/^[ \t]*#/ {next} NF==0 {next} { if (!h) { h=1; if (NF>1) { print $2; exit } ; next } print $1; exit }' "$1"; }

rows=()
for p in "${pairs[@]}"; do
  d="$base/$p"
  mkdir -p "$d"
  case "$p" in
    wolf)  src="$data/tosca/wolf0.off";  tgt="$data/tosca/wolf1.off";  kind=identity;;
    horse) src="$data/tosca/horse0.off"; tgt="$data/tosca/horse5.off"; kind=identity;;
    cat5k) src="$data/tosca_5k/cat0.off"; tgt="$data/tosca_5k/cat1.off"; kind=vts
           svts="$data/tosca_5k/corres/cat0.vts"; tvts="$data/tosca_5k/corres/cat1.vts";;
    catlion) src="$data/sumner/cat-reference.obj"; tgt="$data/sumner/lion-reference.obj"; kind=markers;;
    lioncat) src="$data/sumner/lion-reference.obj"; tgt="$data/sumner/cat-reference.obj"; kind=dense;;
    *) echo "accuracy: error: unknown pair $p" >&2; exit 2;;
  esac
  python3 "$root/scripts/shuffle_mesh.py" "$tgt" "$d/target.off" --seed "$seed" --perm-out "$d/target.perm"
  case "$kind" in
    identity) n=$(nverts "$src"); seq_vts "$n" > "$d/gt_src.vts"; seq_vts "$n" > "$d/gt_tgt_orig.vts";;
    vts) cp "$svts" "$d/gt_src.vts"; cp "$tvts" "$d/gt_tgt_orig.vts";;
    markers) grep -oE '"[0-9]+:[0-9]+"' "$data/sumner/markers-cat-lion.yml" | tr -d '"' |
               awk -F: '{print $1+1 > "'"$d/gt_src.vts"'"; print $2+1 > "'"$d/gt_tgt_orig.vts"'"}';;
    dense) awk 'NF {print NR}' "$data/sumner/lion2cat_pyfm.txt" > "$d/gt_src.vts"
           awk 'NF {print $1+1}' "$data/sumner/lion2cat_pyfm.txt" > "$d/gt_tgt_orig.vts";;
  esac
  python3 "$root/scripts/shuffle_mesh.py" --remap-vts "$d/target.perm" "$d/gt_tgt_orig.vts" "$d/gt_tgt.vts"
  start=$(date +%s.%N)
  make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$d/target.off" OUT="$d" \
       GT="$d/gt_src.vts,$d/gt_tgt.vts" pipeline evaluate
  end=$(date +%s.%N)
  rows+=("$(python3 - "$d/metrics.json" "$p" "$start" "$end" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
g = m.get("ground_truth", {})
print(f"| {sys.argv[2]} | {g.get('evaluated', 0)} | {g.get('mean', float('nan')):.4f} | "
      f"{g.get('median', float('nan')):.4f} | {g.get('p95', float('nan')):.4f} | "
      f"{m.get('coverage', 0):.4f} | {m.get('flipped_count', 0)} ({100 * m.get('flipped_fraction', 0):.2f}%) | "
      f"{float(sys.argv[4]) - float(sys.argv[3]):.1f} |")
PY
)")
done
{
  echo "| pair | evaluated | mean | median | p95 | coverage | flipped | time (s) |"
  echo "|---|---|---|---|---|---|---|---|"
  printf '%s\n' "${rows[@]}"
} | tee "$base/table.md"
