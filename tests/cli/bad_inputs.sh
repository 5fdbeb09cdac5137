#!/usr/bin/env bash
# The bad-input matrix: every executable, fed broken meshes and broken or mismatched JSON, must
# exit 3 with one line on stderr naming the file, and leave no output file behind.
set -u
root="${XPARAM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}"
bin="${XPARAM_BIN_DIR:-$root/build/bin}"
src="$root/examples/data/cow.off"; tgt="$root/examples/data/bull.off"
[ -f "$src" ] || { echo "skip: examples not fetched"; exit 0; }
t="$(mktemp -d)"
trap 'rm -rf "$t"' EXIT
fail=0; n=0
# A valid run to take intermediates from.
make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$tgt" OUT="$t/ok" BIN="$bin" pipeline >/dev/null 2>&1 \
  || { echo "FAIL: reference pipeline run"; exit 1; }
ok="$t/ok"

# expect3 NAME FILE-THAT-MUST-BE-NAMED OUTPUT -- command...
expect3() {
  local name="$1" named="$2" out="$3"; shift 4
  rm -f "$out"
  "$@" >"$t/stdout" 2>"$t/stderr"; local rc=$?
  n=$((n+1))
  local lines; lines=$(wc -l < "$t/stderr")
  if [ $rc != 3 ]; then echo "FAIL: $name: exit $rc (expected 3): $(head -c 300 "$t/stderr")"; fail=1
  elif [ "$lines" != 1 ]; then echo "FAIL: $name: $lines lines on stderr: $(head -c 300 "$t/stderr")"; fail=1
  elif ! grep -qF -- "$named" "$t/stderr"; then echo "FAIL: $name: message does not name $named: $(cat "$t/stderr")"; fail=1
  elif [ -e "$out" ]; then echo "FAIL: $name: left an output file"; fail=1
  elif ls -a "$(dirname "$out")" | grep -q '\.tmp\.'; then echo "FAIL: $name: left a temporary file"; fail=1
  else echo "ok: $name"; fi
}

# --- broken meshes ------------------------------------------------------------------------
m="$t/m"; mkdir -p "$m"
: > "$m/empty.off"
head -c 2000 "$src" > "$m/truncated.off"
head -c 3000 /dev/urandom > "$m/garbage.ply"
awk 'NR==3 {$1="nan"} {print}' "$src" > "$m/nan.off"
printf 'OFF\n5 3 0\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n0 0 1\n3 0 1 2\n3 1 0 3\n3 0 1 4\n' > "$m/nonmanifold.off"
# open: the cow without its first 200 faces (one large hole)
awk 'NR==2 {print $1, $2-200, $3; next} NR>2+2904 && NR<=2+2904+200 {next} {print}' "$src" > "$m/open.off"
# two components: a tetrahedron twice
printf 'OFF\n8 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 0 0\n6 0 0\n5 1 0\n5 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 4 6 5\n3 4 5 7\n3 4 7 6\n3 5 6 7\n' > "$m/twocomp.off"
for bad in empty truncated garbage nan nonmanifold open twocomp; do
  f="$(ls "$m/$bad".*)"
  expect3 "skeletonize $bad mesh" "$f" "$t/o.json" -- "$bin/xparam-skeletonize" --mesh "$f" --out "$t/o.json"
  # The viewer draws meshes of several components on purpose.
  [ $bad != twocomp ] && expect3 "render $bad mesh" "$f" "$t/o.png" -- "$bin/xparam-render" --mesh "$f" --out "$t/o.png"
  expect3 "evaluate $bad source mesh" "$f" "$t/o.json" -- "$bin/xparam-evaluate" --source-mesh "$f" --target-mesh "$tgt" --map "$ok/map.json" --out "$t/o.json"
  expect3 "reproject $bad target mesh" "$f" "$t/o.json" -- "$bin/xparam-reproject" --smoothed "$ok/smoothed.json" --source-mesh "$src" --target-mesh "$f" --out "$t/o.json"
done

# --- broken JSON ----------------------------------------------------------------------------
j="$t/j"; mkdir -p "$j"
sed 's/"xparam.skeleton\/1"/"xparam.match\/1"/' "$ok/source.skel.json" > "$j/wrongkind.skel.json"
sed 's/"xparam.skeleton\/1"/"xparam.skeleton\/2"/' "$ok/source.skel.json" > "$j/newer.skel.json"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); del d['vertex_node']; json.dump(d, open(sys.argv[2],'w'))" "$ok/source.skel.json" "$j/missing.skel.json"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d['edges'][0][0]=10**6; json.dump(d, open(sys.argv[2],'w'))" "$ok/source.skel.json" "$j/range.skel.json"
head -c 500 "$ok/source.skel.json" > "$j/truncated.skel.json"
for bad in wrongkind newer missing range truncated; do
  f="$j/$bad.skel.json"
  expect3 "skelmatch $bad skeleton" "$f" "$t/o.json" -- "$bin/xparam-skelmatch" --source "$f" --target "$ok/target.skel.json" --out "$t/o.json"
  expect3 "segment $bad skeleton" "$f" "$t/o.json" -- "$bin/xparam-segment" --source-mesh "$src" --target-mesh "$tgt" --source-skel "$f" --target-skel "$ok/target.skel.json" --match "$ok/match.json" --out "$t/o.json"
done
sed 's/"xparam.parts\/1"/"xparam.parts\/9"/' "$ok/parts.json" > "$j/newer.parts.json"
expect3 "embed newer parts" "$j/newer.parts.json" "$t/o.json" -- "$bin/xparam-embed" --parts "$j/newer.parts.json" --source-mesh "$src" --target-mesh "$tgt" --out "$t/o.json"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d['parts'][0]['source']['faces'].append(10**7); json.dump(d, open(sys.argv[2],'w'))" "$ok/parts.json" "$j/range.parts.json"
expect3 "embed parts ids out of range" "$j/range.parts.json" "$t/o.json" -- "$bin/xparam-embed" --parts "$j/range.parts.json" --source-mesh "$src" --target-mesh "$tgt" --out "$t/o.json"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d['target_face']=d['target_face'][:10]; json.dump(d, open(sys.argv[2],'w'))" "$ok/map.json" "$j/short.map.json"
expect3 "evaluate short map" "$j/short.map.json" "$t/o.json" -- "$bin/xparam-evaluate" --source-mesh "$src" --target-mesh "$tgt" --map "$j/short.map.json" --out "$t/o.json"

# --- intermediates made for other meshes (provenance hashes) -------------------------------
# The same parts, re-serialised: valid, but not the file the embedding/partmap were made from.
python3 -c "import json,sys; json.dump(json.load(open(sys.argv[1])), open(sys.argv[2],'w'))" "$ok/parts.json" "$j/other.parts.json"
other="$root/examples/data/triceratops.off"
expect3 "skelmatch skeleton of another mesh" "$ok/source.skel.json" "$t/o.json" -- "$bin/xparam-skelmatch" --source "$ok/source.skel.json" --target "$ok/target.skel.json" --source-mesh "$other" --target-mesh "$tgt" --out "$t/o.json"
expect3 "segment skeletons swapped" "$ok/target.skel.json" "$t/o.json" -- "$bin/xparam-segment" --source-mesh "$src" --target-mesh "$tgt" --source-skel "$ok/target.skel.json" --target-skel "$ok/source.skel.json" --match "$ok/match.json" --out "$t/o.json"
expect3 "embed parts for another mesh" "$ok/parts.json" "$t/o.json" -- "$bin/xparam-embed" --parts "$ok/parts.json" --source-mesh "$other" --target-mesh "$tgt" --out "$t/o.json"
expect3 "relax embedding for other parts" "$ok/embed.json" "$t/o.json" -- "$bin/xparam-relax" --embedding "$ok/embed.json" --parts "$j/other.parts.json" --source-skel "$ok/source.skel.json" --target-skel "$ok/target.skel.json" --match "$ok/match.json" --source-mesh "$src" --target-mesh "$tgt" --out "$t/o.json"
expect3 "smooth partmap for other parts" "$ok/relaxed.json" "$t/o.json" -- "$bin/xparam-smooth" --parts "$j/other.parts.json" --partmap "$ok/relaxed.json" --source-mesh "$src" --target-mesh "$tgt" --out "$t/o.json"
expect3 "reproject smoothed for another target" "$ok/smoothed.json" "$t/o.json" -- "$bin/xparam-reproject" --smoothed "$ok/smoothed.json" --source-mesh "$src" --target-mesh "$other" --out "$t/o.json"
expect3 "evaluate map for another target" "$ok/map.json" "$t/o.json" -- "$bin/xparam-evaluate" --source-mesh "$src" --target-mesh "$other" --map "$ok/map.json" --out "$t/o.json"

echo "$((n - fail)) passed, $fail failed" | sed 's/^/bad-inputs: /'
exit $fail
