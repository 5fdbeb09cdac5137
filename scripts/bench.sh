#!/usr/bin/env bash
# Speed benchmark: runs the pipeline stage by stage on pairs of increasing size, N times each, and
# prints per-stage median wall time and peak resident memory, totals and growth relative to the
# smallest pair, as Markdown tables.
#
# Usage: scripts/bench.sh [-n RUNS] [--bin DIR] [--evaluate] [--out FILE.md] [NAME=SRC:TGT ...]
#   -n RUNS     runs per pair (default 3); the median is reported
#   --bin DIR   stage executables to time (default: a Release build in build-bench, built here
#               with the same settings as Makefile.pipeline's `build`)
#   --evaluate  also time xparam-evaluate (reported, not counted in the pipeline total)
#   --out FILE  also write the tables to FILE
#   NAME=SRC:TGT  pairs to run instead of the defaults: cow-bull (examples, 2.9k/6.2k vertices),
#               cat-lion (sumner, 7.2k/5k), horse0-horse5 (tosca, 19k), david0-david1 (tosca,
#               53k); pairs whose meshes are missing are skipped.
#
# Each stage is called directly, with exactly the command line Makefile.pipeline would run
# (taken from `make -n`), under /usr/bin/time (package `time`, installed when missing). The two
# skeletons run one after the other. Wall times are medians over the runs; memory is the
# maximum resident set size of the stage process (median over the runs). A stage that fails is
# reported as FAIL with its exit code and the rest of that run is skipped.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
shared="$(cd "$root/.." && pwd)/shared/data"
runs=3
bin=""
evaluate=0
out_md=""
pairs=()
while [ $# -gt 0 ]; do
  case "$1" in
    -n) runs="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --evaluate) evaluate=1; shift ;;
    --out) out_md="$2"; shift 2 ;;
    -h|--help) sed -n 2,21p "$0"; exit 0 ;;
    *=*:*) pairs+=("$1"); shift ;;
    *) echo "bench: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if [ ${#pairs[@]} -eq 0 ]; then
  pairs=("cow-bull=$root/examples/data/cow.off:$root/examples/data/bull.off"
         "cat-lion=$shared/sumner/cat-reference.obj:$shared/sumner/lion-reference.obj"
         "horse0-horse5=$shared/tosca/horse0.off:$shared/tosca/horse5.off"
         "david0-david1=$shared/tosca/david0.off:$shared/tosca/david1.off")
fi

if [ ! -x /usr/bin/time ]; then
  echo "bench: installing time"
  SUDO=""
  [ "$(id -u)" != 0 ] && SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends time
fi
[ -f "$root/examples/data/cow.off" ] || bash "$root/scripts/fetch-examples.sh"
if [ -z "$bin" ]; then
  build="${XPARAM_BENCH_BUILD:-$root/build-bench}"
  bash "$root/scripts/install-deps.sh" >/dev/null
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DXPARAM_BUILD_TESTS=OFF >/dev/null
  if ! cmake --build "$build" -j2 >"$build/bench-build.log" 2>&1; then
    tail -n 30 "$build/bench-build.log" >&2
    echo "bench: build failed (log: $build/bench-build.log)" >&2
    exit 2
  fi
  bin="$build/bin"
fi

tmp="$(mktemp -d "${TMPDIR:-/tmp}/xparam-bench.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
targets="pipeline"
[ "$evaluate" = 1 ] && targets="pipeline evaluate"

# The command lines, one file per pair: "label<TAB>command".
for p in "${pairs[@]}"; do
  name="${p%%=*}"
  rest="${p#*=}"
  src="${rest%%:*}"
  tgt="${rest#*:}"
  if [ ! -f "$src" ] || [ ! -f "$tgt" ]; then
    echo "bench: skipping $name (missing $src or $tgt)" >&2
    continue
  fi
  make -n -f "$root/Makefile.pipeline" BIN="$bin" SRC="$src" TGT="$tgt" OUT="$tmp/$name/OUTDIR" \
    $targets | grep -E "^$bin/xparam-" > "$tmp/$name.cmds" || true
  printf '%s\t%s\t%s\n' "$name" "$src" "$tgt" >> "$tmp/pairs.tsv"
done
[ -f "$tmp/pairs.tsv" ] || { echo "bench: no pair to run" >&2; exit 2; }

python3 - "$tmp" "$runs" "$out_md" <<'PY'
import os, shlex, statistics, subprocess, sys, time

tmp, runs, out_md = sys.argv[1], int(sys.argv[2]), sys.argv[3]

def count_vertices(path):
    """Vertex count as written in the file (OFF header or OBJ 'v' lines; else '?')."""
    try:
        if path.lower().endswith(".off"):
            with open(path) as f:
                toks = []
                for line in f:
                    toks += line.split("#")[0].split()
                    if len(toks) >= 2:
                        return int(toks[1]) if toks[0].endswith("OFF") else None
        if path.lower().endswith(".obj"):
            with open(path) as f:
                return sum(1 for line in f if line.startswith("v "))
    except (OSError, ValueError):
        pass
    return None

def label(cmd):
    exe = os.path.basename(cmd[0]).replace("xparam-", "")
    if exe == "skeletonize":
        out = cmd[cmd.index("--out") + 1]
        return "skeletonize (" + ("source" if "source" in os.path.basename(out) else "target") + ")"
    return exe

def load_avg():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])

pairs = []
with open(os.path.join(tmp, "pairs.tsv")) as f:
    for line in f:
        name, src, tgt = line.rstrip("\n").split("\t")
        with open(os.path.join(tmp, name + ".cmds")) as c:
            cmds = [shlex.split(l) for l in c if l.strip()]
        pairs.append((name, src, tgt, cmds))

results = {}  # (pair, stage) -> list of (seconds, MB) or ("FAIL", code)
totals = {}
stages = []
loads = []
for name, src, tgt, cmds in pairs:
    for r in range(runs):
        out = os.path.join(tmp, name, "run%d" % r)
        os.makedirs(out, exist_ok=True)
        total = 0.0
        ok = True
        loads.append(load_avg())
        for cmd in cmds:
            cmd = [a.replace(os.path.join(tmp, name, "OUTDIR"), out) for a in cmd]
            st = label(cmd)
            if st not in stages:
                stages.append(st)
            if not ok:
                continue
            tf = os.path.join(out, "time.txt")
            p = subprocess.run(["/usr/bin/time", "-f", "%e %M", "-o", tf] + cmd,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if p.returncode != 0:
                results.setdefault((name, st), []).append(("FAIL", p.returncode))
                sys.stderr.write("bench: %s run %d: %s failed (exit %d): %s\n" %
                                 (name, r + 1, st, p.returncode, p.stderr.strip()[-300:]))
                ok = False
                continue
            with open(tf) as f:
                wall, rss_kb = f.read().split()[-2:]
            results.setdefault((name, st), []).append((float(wall), int(rss_kb) / 1024.0))
            if st != "evaluate":
                total += float(wall)
        if ok:
            totals.setdefault(name, []).append(total)
        sys.stderr.write("bench: %s run %d/%d: %s\n" %
                         (name, r + 1, runs, ("%.2f s" % total) if ok else "failed"))

def med(name, st):
    v = results.get((name, st), [])
    good = [x for x in v if x[0] != "FAIL"]
    fails = [x for x in v if x[0] == "FAIL"]
    if not good:
        return None, None, (fails[0][1] if fails else None)
    return (statistics.median(x[0] for x in good), statistics.median(x[1] for x in good),
            None)

lines = []
def emit(s=""):
    lines.append(s)

names = [p[0] for p in pairs]
size = {}
for name, src, tgt, _ in pairs:
    size[name] = (count_vertices(src), count_vertices(tgt))
def vk(n):
    return "?" if n is None else ("%.1fk" % (n / 1000.0))
emit("Median wall time [s] / peak RSS [MB] per stage, %d run(s) per pair, %d cores; load "
     "average at the start of the first and the last run: %s / %s." %
     (runs, os.cpu_count(), loads[0], loads[-1]))
emit()
head = "| stage | " + " | ".join("%s (%s → %s)" % (n, vk(size[n][0]), vk(size[n][1]))
                                  for n in names) + " |"
emit(head)
emit("|---" * (len(names) + 1) + "|")
for st in stages:
    cells = []
    for n in names:
        t, m, fail = med(n, st)
        cells.append("FAIL (exit %s)" % fail if fail is not None else
                     ("—" if t is None else "%.2f / %.0f" % (t, m)))
    emit("| %s | %s |" % (st, " | ".join(cells)))
pipeline_stages = [s for s in stages if s != "evaluate"]
cells_sum, cells_e2e, cells_peak = [], [], []
for n in names:
    meds = [med(n, s) for s in pipeline_stages]
    if all(t is not None for t, _, _ in meds):
        cells_sum.append("%.2f" % sum(t for t, _, _ in meds))
        cells_peak.append("%.0f" % max(m for _, m, _ in meds))
    else:
        cells_sum.append("—")
        cells_peak.append("—")
    cells_e2e.append("%.2f" % statistics.median(totals[n]) if n in totals else "—")
emit("| **total (sum of stage medians)** | %s |" % " | ".join("**%s**" % c for c in cells_sum))
emit("| total, median of per-run totals | %s |" % " | ".join(cells_e2e))
# What `make -j2` waits for: the two skeletons run side by side, everything else in sequence.
cells_cp = []
for n in names:
    meds = {s: med(n, s)[0] for s in pipeline_stages}
    if all(t is not None for t in meds.values()):
        skel = [t for s, t in meds.items() if s.startswith("skeletonize")]
        rest = [t for s, t in meds.items() if not s.startswith("skeletonize")]
        cells_cp.append("%.2f" % ((max(skel) if skel else 0.0) + sum(rest)))
    else:
        cells_cp.append("—")
emit("| critical path with `make -j2` (skeletons in parallel) | %s |" % " | ".join(cells_cp))
emit("| peak RSS of any stage [MB] | %s |" % " | ".join(cells_peak))
emit()
# Growth relative to the first (smallest) pair that completed.
base = next((n for n in names if n in totals), None)
if base:
    bt = statistics.median(totals[base])
    bv = sum(v or 0 for v in size[base])
    emit("Growth relative to %s:" % base)
    emit()
    emit("| pair | vertices (source + target) | × vertices | total [s] | × time | "
         + " | ".join("× " + s for s in pipeline_stages) + " |")
    emit("|---" * (5 + len(pipeline_stages)) + "|")
    for n in names:
        v = sum(x or 0 for x in size[n])
        if n not in totals:
            emit("| %s | %d | %.2f | FAIL | — | %s |" % (n, v, v / bv if bv else 0,
                                                      " | ".join("—" for _ in pipeline_stages)))
            continue
        t = statistics.median(totals[n])
        per = []
        for s in pipeline_stages:
            a, _, _ = med(n, s)
            b, _, _ = med(base, s)
            per.append("%.1f" % (a / b) if a is not None and b else "—")
        emit("| %s | %d | %.2f | %.2f | %.1f | %s |" % (n, v, v / bv if bv else 0, t,
                                                       t / bt if bt else 0, " | ".join(per)))
text = "\n".join(lines) + "\n"
print(text, end="")
if out_md:
    with open(out_md, "w") as f:
        f.write(text)
PY
