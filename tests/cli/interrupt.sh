#!/usr/bin/env bash
# Interrupting `make -f Makefile.pipeline pipeline` (cow -> bull) and running it again gives the
# same files as an uninterrupted run. One clean run is the reference; then the pipeline is started
# into a fresh folder several times and interrupted once a given intermediate exists (the test
# polls for it), with SIGINT or SIGTERM to make alone, SIGINT to the whole process group (what
# Ctrl-C does) or SIGKILL to the whole process group (make and the running stage; make runs under
# setsid so that it leads its own group). One SIGKILL is made to leave source.skel.json without
# its PLY files (what a kill a few ms earlier leaves). After each interruption: no process of the
# run outlives make, and every intermediate that exists is complete (JSON parses and carries its
# stage's schema tag and provenance, PLY header complete and body as long as the header says,
# stamps and timing files complete, no unknown file beside them); temporaries (.<name>.tmp.<pid>)
# may be left. Then make runs again: it must succeed, leave every JSON/PLY intermediate, stamp and
# timing file and no temporary (one planted for a writer that is gone included; one of a writer
# that still runs is left alone and not taken for an output), with JSON/PLY files and stamps
# byte-identical to the reference. Then nothing is left to do: make -q says up to date, make -n
# lists no stage, a third make runs none and changes no file.
set -euo pipefail
root="${XPARAM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}"
bin="${XPARAM_BIN_DIR:-$root/build/bin}"
src="$root/examples/data/cow.off"; tgt="$root/examples/data/bull.off"
[ -f "$src" ] && [ -f "$tgt" ] || { echo "skip: examples not fetched (scripts/fetch-examples.sh)"; exit 0; }
for tool in setsid python3 ps pgrep; do
  command -v "$tool" >/dev/null || { echo "skip: $tool not installed"; exit 0; }
done
for s in skeletonize skelmatch segment embed relax smooth reproject; do
  [ -x "$bin/xparam-$s" ] || { echo "FAIL: $bin/xparam-$s does not exist (build first, or set XPARAM_BIN_DIR)"; exit 1; }
done

t="$(mktemp -d)"
groups=()  # process groups this test started; whatever is left of them is killed on exit
cleanup() {
  for g in ${groups[@]+"${groups[@]}"}; do kill -KILL -- "-$g" 2>/dev/null || true; done
  rm -rf "$t"
}
trap cleanup EXIT
# Every run writes to the same folder (input paths are recorded in provenance, so the files are
# only byte-identical for the same OUT); the reference is moved aside.
run="$t/run"
fail=0
bad() { echo "FAIL: $*"; fail=1; }
mk() { make --no-print-directory -f "$root/Makefile.pipeline" SRC="$src" TGT="$tgt" OUT="$run" BIN="$bin" "$@"; }
tmp_files() { (cd "$1" && find . -name '.*.tmp.*' -o -name '*.tmp' | sed 's|^\./||' | sort | tr '\n' ' '); }

# check.py DIR [NAMES]: every intermediate in DIR is complete; with NAMES (the reference's JSON/PLY
# files) any other visible file is reported too. One line per problem, exit 1 if any.
cat > "$t/check.py" <<'PY'
import json, os, re, struct, sys
d = sys.argv[1]
expected = set(sys.argv[2].split()) if len(sys.argv) > 2 else None
schema = {"source.skel.json": "xparam.skeleton/1", "target.skel.json": "xparam.skeleton/1",
          "match.json": "xparam.match/1", "parts.json": "xparam.parts/1",
          "embed.json": "xparam.embedding/1", "relaxed.json": "xparam.partmap/1",
          "smoothed.json": "xparam.smoothed/1", "map.json": "xparam.map/1",
          "metrics.json": "xparam.metrics/1"}
problems = []
def ply(path):
    data = open(path, "rb").read()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        return "PLY header incomplete"
    header = data[:end].decode("ascii", "replace").splitlines()
    body = data[end + len(b"end_header\n"):]
    fmt = next((l.split()[1] for l in header if l.startswith("format ")), None)
    elements = []  # [name, count, [(type, list count type or None)]]
    for l in header:
        w = l.split()
        if w[:1] == ["element"]:
            elements.append([w[1], int(w[2]), []])
        elif w[:1] == ["property"] and elements:
            elements[-1][2].append((w[-2], w[2]) if w[1] == "list" else (w[1], None))
    if not elements:
        return "PLY header declares no element"
    if fmt == "ascii":
        lines = [l for l in body.split(b"\n") if l.strip()]
        want = sum(e[1] for e in elements)
        return None if len(lines) == want else "PLY body has %d lines, header says %d" % (len(lines), want)
    codes = {"char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
             "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I", "uint32": "I",
             "float": "f", "float32": "f", "double": "d", "float64": "d"}
    order = "<" if fmt == "binary_little_endian" else ">"
    pos = 0
    try:
        for _, count, props in elements:
            fixed = all(c is None for _, c in props)
            if fixed:
                pos += count * struct.calcsize(order + "".join(codes[t] for t, _ in props))
                continue
            for _ in range(count):
                for t, c in props:
                    if c is None:
                        pos += struct.calcsize(order + codes[t])
                    else:
                        n = struct.unpack_from(order + codes[c], body, pos)[0]
                        pos += struct.calcsize(order + codes[c]) + n * struct.calcsize(order + codes[t])
    except struct.error:
        return "PLY body shorter than its header says"
    return None if pos == len(body) else "PLY body is %d bytes, header says %d" % (len(body), pos)
for name in sorted(os.listdir(d)):
    path = os.path.join(d, name)
    if name.startswith(".") or os.path.isdir(path):
        continue
    if expected is not None and name not in expected:
        problems.append("%s: unexpected file (not an output of the pipeline)" % name)
        continue
    try:
        if name.endswith(".json"):
            doc = json.load(open(path))
            if name in schema and doc.get("schema") != schema[name]:
                problems.append("%s: schema tag %r, expected %r" % (name, doc.get("schema"), schema[name]))
            elif not isinstance(doc.get("provenance"), dict) or "tool" not in doc["provenance"]:
                problems.append("%s: no provenance block" % name)
        elif name.endswith(".ply"):
            why = ply(path)
            if why:
                problems.append("%s: %s" % (name, why))
    except Exception as e:  # truncated JSON, unreadable file, ...
        problems.append("%s: not a complete file (%s: %s)" % (name, type(e).__name__, e))
for sub, complete in ((".stamps", lambda s, n: s.startswith("exe=") and "\nparams_sha=" in s and
                       (not n.startswith("evaluate") or "\ngt=" in s)),
                      (".timings", lambda s, n: not n.endswith(".txt") or
                       re.fullmatch(r"#[^\n]*\n[0-9]+\.[0-9]{3}\n", s) is not None)):
    p = os.path.join(d, sub)
    for name in sorted(os.listdir(p)) if os.path.isdir(p) else []:
        if name.endswith(".tmp") or ".tmp." in name:
            continue
        if not complete(open(os.path.join(p, name)).read(), name):
            problems.append("%s/%s: incomplete" % (sub, name))
for line in problems:
    print(line)
sys.exit(1 if problems else 0)
PY

echo "reference: one uninterrupted run"
t0=$SECONDS
if ! mk -s pipeline >"$t/reference.log" 2>&1; then
  echo "FAIL: the uninterrupted reference run failed:"; tail -n 20 "$t/reference.log"; exit 1
fi
mv "$run" "$t/ref"
outputs="$(cd "$t/ref" && ls -- *.json *.ply)"
[ "$(echo "$outputs" | wc -l)" -ge 15 ] || { echo "FAIL: the reference run left only: $outputs"; exit 1; }
python3 "$t/check.py" "$t/ref" "$outputs" >"$t/check.out" ||
  { echo "FAIL: the checker rejects the uninterrupted run:"; cat "$t/check.out"; exit 1; }
echo "ok: reference ($(echo "$outputs" | wc -l) JSON/PLY files, $((SECONDS - t0)) s)"

# interrupt NAME FILE[:STAGE] SIGNAL WHO [window|temporaries]: the pipeline into a fresh folder,
# SIGNAL sent to make (WHO=make) or to its process group (WHO=group) as soon as FILE exists there
# (and this run's executable STAGE has started); then the checks above. 'window': the state of a
# kill between source.skel.json and its PLY files is made certain; 'temporaries': temporaries
# like those of killed writers (and one of a live writer) are added before the re-run.
interrupt() {
  local name="$1" file="${2%%:*}" stage="" sig="$3" who="$4" plant="${5:-}" pid rc=0 f left
  [ "$file" = "$2" ] || stage="${2#*:}"
  echo "--- $name: SIG$sig to $who once $file exists${stage:+ and $stage runs}"
  rm -rf "$run"
  # Background commands of a script start with SIGINT ignored, and make would inherit that;
  # env restores it. setsid does not fork here (the script's job is no group leader), so $! is
  # make itself and its process group.
  setsid env --default-signal=INT make --no-print-directory -f "$root/Makefile.pipeline" \
    SRC="$src" TGT="$tgt" OUT="$run" BIN="$bin" pipeline >"$t/$name.log" 2>&1 &
  pid=$!
  groups+=("$pid")
  local deadline=$((SECONDS + 60))
  until [ -e "$run/$file" ] && { [ -z "$stage" ] || pgrep -g "$pid" -x "${stage:0:15}" >/dev/null; }; do
    if ! kill -0 "$pid" 2>/dev/null || [ $SECONDS -ge $deadline ]; then
      bad "$name: make ended (or took over 60 s) before $file appeared${stage:+ and $stage ran}:"
      tail -n 5 "$t/$name.log"
      kill -KILL -- "-$pid" 2>/dev/null || true; { wait "$pid"; } 2>/dev/null || true; return
    fi
    sleep 0.01
  done
  if [ "$(ps -o pgid= -p "$pid" | tr -d ' ')" != "$pid" ]; then
    bad "$name: make ($pid) does not lead its own process group (setsid forked?)"
    kill -KILL -- "-$pid" "$pid" 2>/dev/null || true; { wait "$pid"; } 2>/dev/null || true; return
  fi
  if [ "$who" = make ]; then kill -s "$sig" "$pid" || true; else kill -s "$sig" -- "-$pid" || true; fi
  { wait "$pid"; } 2>/dev/null || rc=$?
  [ "$rc" != 0 ] || bad "$name: make exited 0 after SIG$sig (it finished before the signal?)"
  # make has exited: the stage it was running must be gone too, else it goes on writing outputs
  # after make has cleaned up, and over those of the next run. A make that saw the signal waits
  # for its children; after a SIGKILL the kernel may take a moment to finish them off.
  local survivors
  for _ in $(seq 50); do
    survivors="$(ps -eo pgid=,stat=,args= | awk -v g="$pid" '$1 == g && $2 !~ /^Z/ { $1 = $2 = ""; print }')"
    [ -n "$survivors" ] && [ "$sig" = KILL ] || break
    sleep 0.1
  done
  if [ -n "$survivors" ]; then
    bad "$name: still running after make exited on SIG$sig: $(echo "$survivors" | cut -c1-100 | tr '\n' ';')"
    kill -KILL -- "-$pid" 2>/dev/null || true
  fi
  if ! python3 "$t/check.py" "$run" "$outputs" >"$t/check.out"; then
    bad "$name: half-written or unknown intermediates after SIG$sig:"; sed 's/^/  /' "$t/check.out"
  fi
  left="$(tmp_files "$run")"
  echo "  after SIG$sig: make exited $rc; $(cd "$run" && ls -- *.json *.ply 2>/dev/null | wc -l) JSON/PLY files left$(
    [ -z "$left" ] || echo "; temporaries left: ${left% }")"
  if [ "$plant" = window ]; then
    # skeletonize writes source.skel.json, then its two PLY files, and its recipe removed the
    # timing file before it started: what a SIGKILL between the JSON and the PLY files leaves
    # (a window of milliseconds, hit by the kill above only now and then) is made certain here.
    if [ -e "$run/source.skelmap.ply" ]; then
      rm -f "$run/source.skel.ply" "$run/source.skelmap.ply" "$run/.timings/skeletonize-source.txt"
      echo "  (the kill came after source.skel.json's PLY files: removed them and the timing file)"
    else
      echo "  (the kill came between source.skel.json and its PLY files)"
    fi
  fi

  local dead="" live=""
  if [ "$plant" = temporaries ]; then
    # A pid that no longer runs (the writer was killed) and one that does (this shell).
    sh -c 'exit 0' & dead=$!; wait "$dead" || true
    printf '{"schema": "xparam.map/1", "bary": [[0.25, 0.5' > "$run/.map.json.tmp.$dead"
    printf 'ply\nformat ascii 1.0\nelement vertex 3\n' > "$run/.source_on_target.ply.tmp.$dead"
    printf '{"schema": "xparam.smoothed/1"' > "$run/.smoothed.json.tmp.$dead"
    live="$run/.map.json.tmp.$$"
    printf '{"schema": "xparam.map/1", "bary": [' > "$live"
  fi

  if ! mk -s pipeline >"$t/$name.rerun.log" 2>&1; then
    bad "$name: re-run after SIG$sig failed:"; tail -n 10 "$t/$name.rerun.log" | sed 's/^/  /'; return
  fi
  local n=0 diff=0
  for f in $outputs; do
    n=$((n + 1))
    if [ ! -f "$run/$f" ]; then bad "$name: $f missing after the re-run"; diff=1
    elif ! cmp -s "$t/ref/$f" "$run/$f"; then bad "$name: $f differs from the uninterrupted run"; diff=1; fi
  done
  for f in $(cd "$t/ref/.stamps" && ls); do
    cmp -s "$t/ref/.stamps/$f" "$run/.stamps/$f" || { bad "$name: stamp $f differs from the uninterrupted run"; diff=1; }
  done
  for f in $(cd "$t/ref/.timings" && ls); do
    [ -f "$run/.timings/$f" ] || { bad "$name: no timing file .timings/$f after the re-run"; diff=1; }
  done
  python3 "$t/check.py" "$run" "$outputs" >"$t/check.out" ||
    { bad "$name: after the re-run:"; sed 's/^/  /' "$t/check.out"; diff=1; }
  [ "$diff" = 1 ] || echo "ok: $name: re-run exits 0, $n JSON/PLY files and the stamps identical to the uninterrupted run"
  if [ -n "$live" ]; then
    if [ ! -f "$live" ]; then bad "$name: the re-run removed the temporary of a writer that still runs ($live)"
    else echo "ok: $name: a live writer's temporary is kept and not taken for map.json"; rm -f "$live"; fi
  fi
  left="$(tmp_files "$run")"
  if [ -n "$left" ]; then
    bad "$name: temporaries left after the re-run (not cleaned up): ${left% }"
    if [ -n "$dead" ] && kill -0 "$dead" 2>/dev/null; then echo "  (pid $dead was reused meanwhile: its planted temporary counts as live)"; fi
  elif [ "$plant" = temporaries ]; then
    echo "ok: $name: the re-run removed the planted temporaries of dead writers"
  fi

  # Nothing left to do: make -n lists no stage command, make -q says up to date, make runs no
  # stage and changes no file.
  local before after idle=1
  before="$(cd "$run" && find . -type f -printf '%p %T@ %s\n' | sort)"
  mk -n pipeline >"$t/dry.out" 2>&1 || { bad "$name: make -n failed: $(tail -n 3 "$t/dry.out")"; idle=0; }
  if grep -E "^$bin/xparam-[a-z]+ " "$t/dry.out" >"$t/n.out"; then
    bad "$name: make -n after the re-run still lists stages: $(cut -c1-60 "$t/n.out" | tr '\n' ';')"; idle=0
  fi
  mk -q pipeline || { bad "$name: make -q after the re-run says the pipeline is not up to date"; idle=0; }
  mk pipeline >"$t/third.out" 2>&1 || { bad "$name: third make failed: $(tail -n 3 "$t/third.out")"; idle=0; }
  if grep -E "^'?$bin/xparam-[a-z]+ " "$t/third.out" >"$t/n.out"; then
    bad "$name: a third make re-ran: $(cut -c1-60 "$t/n.out" | tr '\n' ';')"; idle=0
  fi
  after="$(cd "$run" && find . -type f -printf '%p %T@ %s\n' | sort)"
  if [ "$before" != "$after" ]; then
    bad "$name: a third make changed files: $(diff <(echo "$before") <(echo "$after") | grep '^[<>]' | cut -c1-80 | tr '\n' ';')"; idle=0
  fi
  [ "$idle" = 0 ] || echo "ok: $name: a third make has nothing to do"
}

interrupt skeleton-int-make source.skel.json INT make
interrupt skeleton-kill-group source.skel.json KILL group window
interrupt parts-term-make parts.json:xparam-embed TERM make
interrupt relaxed-kill-group relaxed.json KILL group temporaries
interrupt smoothed-int-group smoothed.json:xparam-reproject INT group

echo "interrupt: $((SECONDS - t0)) s"
[ "$fail" = 0 ] && echo "interrupt: all checks passed"
exit "$fail"
