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
# Tiny hand-made documents: a valid one per context-free reader, and a bare schema tag each.
for k in skeleton:json_skeleton match:json_match parts:json_parts embedding:json_embedding \
         partmap:json_partmap smoothed:json_smoothed map:json_map; do
  printf '{"schema":"xparam.%s/1"}' "${k%%:*}" > "$seeds/${k#*:}/minimal.json"
done
cat > "$seeds/json_skeleton/path3.json" <<'JSON'
{"schema":"xparam.skeleton/1","mesh":{"vertices":4,"faces":4},"D":2,"terminals":[0,2],"junctions":[],"nodes":[{"id":0,"position":[0,0,0],"radius":0.1,"vertices":[0]},{"id":1,"position":[1,0,0],"radius":0.1,"vertices":[1,2]},{"id":2,"position":[2,0,0],"radius":0.1,"vertices":[3]}],"edges":[[0,1],[1,2]],"branches":[{"id":0,"nodes":[0,1,2],"arc":[0,1,2],"length":2}],"vertex_node":[0,1,1,2],"vertex_branch":[0,0,0,0],"vertex_t":[0,1,1,2],"vertex_point":[[0,0,0],[1,0,0],[1,0,0],[2,0,0]]}
JSON
cat > "$seeds/json_skeleton/star3.json" <<'JSON'
{"schema":"xparam.skeleton/1","mesh":{"vertices":4,"faces":4},"D":2,"terminals":[1,2,3],"junctions":[0],"nodes":[{"id":0,"position":[0,0,0],"radius":0.2,"vertices":[0]},{"id":1,"position":[1,0,0],"radius":0.1,"vertices":[1]},{"id":2,"position":[0,1,0],"radius":0.1,"vertices":[2]},{"id":3,"position":[0,0,1],"radius":0.1,"vertices":[3]}],"edges":[[0,1],[0,2],[0,3]],"branches":[],"vertex_node":[0,1,2,3],"vertex_branch":[0,0,1,2],"vertex_t":[0,1,1,1],"vertex_point":[[0,0,0],[1,0,0],[0,1,0],[0,0,1]]}
JSON
cat > "$seeds/json_parts/one_part.json" <<'JSON'
{"schema":"xparam.parts/1","source_mesh":{"vertices":4,"faces":4},"target_mesh":{"vertices":4,"faces":4},"cuts":[{"id":0,"source_node":1,"target_node":1,"parts":[0,0],"source":{"branch":0,"t":0.5},"target":{"branch":0,"t":0.5}}],"parts":[{"id":0,"source_faces":[0,1,2],"target_faces":[0,1,2],"source":{"nodes":[0,1],"core_faces":[0,1],"faces":[0,1,2],"boundaries":[{"vertices":[0,1,2],"cut":0,"open":true,"fill":"none"},{"vertices":[1,2,3],"cut":1,"open":false,"fill":"fan"}]},"target":{"nodes":[0,1],"core_faces":[0],"faces":[0,1,2],"boundaries":[{"vertices":[0,1,2],"cut":0,"open":true,"fill":"none"}]},"open_cut":0,"matching_points":[{"source_vertex":0,"target_vertex":1,"origin":"auto","cut":0}]}]}
JSON
cat > "$seeds/json_embedding/one_part.json" <<'JSON'
{"schema":"xparam.embedding/1","source_mesh":{"vertices":4,"faces":4},"target_mesh":{"vertices":4,"faces":4},"parts":[{"id":0,"source":{"vertices":[0,1,2,-1],"temporary_loop":[-1,-1,-1,0],"faces":[[0,1,3],[1,2,3],[2,0,3]],"global_faces":[0,1,-1],"uv":[[1,0],[-0.5,0.8660254],[-0.5,-0.8660254],[0,0]],"circle":[0,1,2],"stats":{"vertices":4,"faces":3,"temporary_vertices":1,"circle_vertices":3,"flipped":0,"degenerate":0,"floored_weights":0,"l2_stretch_initial":1.2,"l2_stretch_final":1.1,"iterations":3,"stop_reason":"converged"}},"target":{"vertices":[0,1,2],"temporary_loop":[-1,-1,-1],"faces":[[0,1,2]],"global_faces":[3],"uv":[[1,0],[-0.5,0.8660254],[-0.5,-0.8660254]],"circle":[0,1,2]},"matching_angles":[0.0]}]}
JSON
cat > "$seeds/json_partmap/one_part.json" <<'JSON'
{"schema":"xparam.partmap/1","source_mesh":{"vertices":4,"faces":4},"target_mesh":{"vertices":4,"faces":4},"parts":[{"id":0,"vertices":[0,1,2,-1],"uv":[[1,0],[-0.5,0.8660254],[-0.5,-0.8660254],[0,0]],"target_face":[0,0,0,-1],"bary":[[1,0,0],[0,1,0],[0,0,1],[0.3333333333333333,0.3333333333333333,0.3333333333333334]],"local_face":[0,0,0,1],"point":[[0,0,0],[1,0,0],[0,1,0],[0.3,0.3,0]],"outside":[0,0,0.01,0],"target_vertices":[0,1,2,-1],"target_faces":[[0,1,2],[0,1,3]],"target_uv":[[1,0],[-0.5,0.8660254],[-0.5,-0.8660254],[0,0]],"stats":{"iterations":2,"converged":true,"stop_reason":"converged","flipped":0}}]}
JSON
cat > "$seeds/json_smoothed/small.json" <<'JSON'
{"schema":"xparam.smoothed/1","source_mesh":{"vertices":4,"faces":4},"target_mesh":{"vertices":4,"faces":4},"position":[[0,0,0],[1,0,0],[0,1,0],[0,0,1]],"status":[0,1,2,0],"stats":{"blended_vertices":1}}
JSON
du -sh "$seeds"/* "$ctx"
