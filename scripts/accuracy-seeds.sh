#!/usr/bin/env bash
# Accuracy over several shuffle seeds: scripts/accuracy.sh once per seed (each target shuffled and
# moved differently), then one Markdown table per pair over the seeds: mean of the mean errors,
# the worst mean, the worst p95 and the flips of every seed. Flip counts and errors depend on the
# input order, so compare changes over seeds, never one run. Writes out/accuracy-seeds/table.md.
# usage: scripts/accuracy-seeds.sh [--seeds 1,2,3,7] [--jobs 2] [pair ...]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seeds="1,2,3,7"
jobs=2
while [ $# -gt 0 ]; do
  case "$1" in
    --seeds) seeds="$2"; shift 2;;
    --jobs) jobs="$2"; shift 2;;
    *) break;;
  esac
done
base="${XPARAM_ACCURACY_OUT:-$root/out/accuracy-seeds}"
mkdir -p "$base"
[ "${XPARAM_NO_BUILD:-0}" = 1 ] || make -s -f "$root/Makefile.pipeline" build >/dev/null
IFS=, read -r -a list <<< "$seeds"
pids=()
for s in "${list[@]}"; do
  XPARAM_NO_BUILD=1 XPARAM_ACCURACY_OUT="$base/seed$s" bash "$root/scripts/accuracy.sh" --seed "$s" "$@" \
    > "$base/seed$s.log" 2>&1 &
  pids+=($!)
  if [ ${#pids[@]} -ge "$jobs" ]; then wait "${pids[0]}" || { echo "accuracy-seeds: error: seed run failed (see $base/seed*.log)" >&2; exit 1; }; pids=("${pids[@]:1}"); fi
done
for p in "${pids[@]}"; do wait "$p" || { echo "accuracy-seeds: error: seed run failed (see $base/seed*.log)" >&2; exit 1; }; done
python3 - "$base" "$seeds" <<'PY' | tee "$base/table.md"
import glob, json, os, sys
base, seeds = sys.argv[1], sys.argv[2].split(",")
rows = {}
for s in seeds:
    for m in sorted(glob.glob(f"{base}/seed{s}/*/metrics.json")):
        pair = os.path.basename(os.path.dirname(m))
        d = json.load(open(m)); g = d.get("ground_truth", {})
        rows.setdefault(pair, []).append((s, g.get("mean", float("nan")), g.get("p95", float("nan")),
                                          d.get("flipped_count", 0)))
print(f"| pair | seeds | mean of means | worst mean | worst p95 | flips per seed |")
print("|---|---|---|---|---|---|")
for pair, r in rows.items():
    means = [x[1] for x in r]
    print(f"| {pair} | {','.join(x[0] for x in r)} | {sum(means) / len(means):.4f} | {max(means):.4f} | "
          f"{max(x[2] for x in r):.4f} | {' / '.join(str(x[3]) for x in r)} |")
PY
