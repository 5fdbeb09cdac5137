#!/usr/bin/env bash
# Regenerates the fuzz seed corpora (tests/fuzz/seeds/<target>/) and the fuzz context
# (tests/fuzz/context/): tiny crafted meshes in every format, and the intermediates of the
# pipeline run on a small synthetic quadruped pair (so the match and map seeds agree with the
# context skeletons and meshes). JSON seeds are written compactly (no indentation).
# Usage: tests/fuzz/make-seeds.sh [BIN-DIR]
#   BIN-DIR: the stage executables (default build-bench/bin, else build/bin). Needs the fuzz
#   build (scripts/fuzz.sh builds it; XPARAM_FUZZ_BUILD, default build-fuzz) for the generator.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
fuzz_build="${XPARAM_FUZZ_BUILD:-$root/build-fuzz}"
bin="${1:-}"
if [ -z "$bin" ]; then
  bin="$root/build-bench/bin"
  [ -x "$bin/xparam-reproject" ] || bin="$root/build/bin"
fi
[ -x "$bin/xparam-reproject" ] || { echo "make-seeds: no stage executables in $bin" >&2; exit 2; }
cmake --build "$fuzz_build" --target xparam-fuzz-make-seeds >/dev/null
tmp="$(mktemp -d "${TMPDIR:-/tmp}/xparam-make-seeds.XXXXXX")"
ASAN_OPTIONS=detect_leaks=0 "$fuzz_build/xparam-fuzz-make-seeds" "$tmp/gen"
if ! make -s -f "$root/Makefile.pipeline" BIN="$bin" SRC="$tmp/gen/pair/source.off" \
  TGT="$tmp/gen/pair/target.off" OUT="$tmp/out" pipeline; then
  echo "make-seeds: the pipeline failed on the synthetic pair; files kept in $tmp" >&2
  exit 1
fi
trap 'rm -rf "$tmp"' EXIT

seeds="$root/tests/fuzz/seeds"
ctx="$root/tests/fuzz/context"
mkdir -p "$ctx"
for t in mesh_off mesh_obj mesh_ply mesh_stl; do
  rm -rf "${seeds:?}/$t"
  mkdir -p "$seeds/$t"
  cp "$tmp/gen/$t"/* "$seeds/$t/"
done
cp "$tmp/gen/pair/source.off" "$tmp/gen/pair/target.off" "$ctx/"
compact() { python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); open(sys.argv[2],"w").write(json.dumps(d,separators=(",",":")))' "$1" "$2"; }
compact "$tmp/out/source.skel.json" "$ctx/source.skel.json"
compact "$tmp/out/target.skel.json" "$ctx/target.skel.json"
while read -r target files; do
  rm -rf "${seeds:?}/$target"
  mkdir -p "$seeds/$target"
  for f in $files; do compact "$tmp/out/$f" "$seeds/$target/$f"; done
done <<'LIST'
json_skeleton source.skel.json target.skel.json
json_match match.json
json_parts parts.json
json_embedding embed.json
json_partmap relaxed.json
json_smoothed smoothed.json
json_map map.json
LIST
# A few tiny hand-made documents (each is refused, but reaches the typed readers).
for k in skeleton:json_skeleton match:json_match parts:json_parts embedding:json_embedding \
         partmap:json_partmap smoothed:json_smoothed map:json_map; do
  printf '{"schema":"xparam.%s/1"}' "${k%%:*}" > "$seeds/${k#*:}/minimal.json"
done
du -sh "$seeds"/* "$ctx"
