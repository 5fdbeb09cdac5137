// Fuzzing entry points for the mesh and JSON readers, shared by the libFuzzer targets
// (tests/fuzz/fuzz_target.cpp, built by tests/fuzz/CMakeLists.txt through scripts/fuzz.sh) and
// the regression test (tests/test_fuzz_regressions.cpp, part of the normal test suite).
//
// run_fuzz_target(name, data, size) feeds one input to one reader the way the stages do
// (read_json_document / parse_json_document + parse_fields around every *_from_json, and
// load_mesh with the default options). It returns normally on success and on
// InvalidInputError (the documented reaction to bad input), saying which (FuzzOutcome); every
// other exception escapes, so the caller sees it. With XPARAM_FUZZ_VERBOSE set, whether each input
// was accepted or refused (and why) is printed on stderr (to check that seeds are valid). Crashes,
// hangs and undefined behaviour are caught by the sanitizers.
//
// The readers that validate against other inputs (match.json against two skeletons, map.json
// against the source vertex count and the target mesh) get them from the context folder
// tests/fuzz/context (a small synthetic pair; the seeds in tests/fuzz/seeds were made from it
// by tests/fuzz/make-seeds.sh). The includer defines XPARAM_FUZZ_CONTEXT_DIR or calls
// fuzz_context(dir) first.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/embedding_io.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/map_io.h"
#include "common/partmap_io.h"
#include "common/parts.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "common/smoothed_io.h"

namespace xparam {
namespace fuzz {

/// The inputs the context-dependent readers are checked against.
struct FuzzContext {
  Skeleton source_skeleton;  ///< context/source.skel.json
  Skeleton target_skeleton;  ///< context/target.skel.json
  int source_vertices = 0;   ///< of context/source.off (repaired)
  Mesh target_mesh;          ///< context/target.off (repaired)
};

/// Loads the context once from `dir` (the first call decides; later calls return it).
inline const FuzzContext& fuzz_context(const std::string& dir = "") {
  static std::unique_ptr<FuzzContext> ctx;
  if (ctx) return *ctx;
  std::string d = dir;
#ifdef XPARAM_FUZZ_CONTEXT_DIR
  if (d.empty()) d = XPARAM_FUZZ_CONTEXT_DIR;
#endif
  if (d.empty()) throw std::runtime_error("fuzz_context: no context folder given");
  auto c = std::make_unique<FuzzContext>();
  const std::string ss = d + "/source.skel.json", ts = d + "/target.skel.json";
  c->source_skeleton = parse_fields(
      ss, [&] { return skeleton_from_json(read_json_document(ss, "skeleton", 1), ss); });
  c->target_skeleton = parse_fields(
      ts, [&] { return skeleton_from_json(read_json_document(ts, "skeleton", 1), ts); });
  c->source_vertices = load_mesh(d + "/source.off").mesh.num_vertices();
  c->target_mesh = load_mesh(d + "/target.off").mesh;
  ctx = std::move(c);
  return *ctx;
}

/// Names of the targets: mesh_off, mesh_obj, mesh_ply, mesh_stl, json_skeleton, json_parts,
/// json_match, json_embedding, json_partmap, json_smoothed, json_map.
inline const std::vector<std::string>& fuzz_target_names() {
  static const std::vector<std::string> names = {"mesh_off",      "mesh_obj",       "mesh_ply",
                                                 "mesh_stl",      "json_skeleton",  "json_parts",
                                                 "json_match",    "json_embedding", "json_partmap",
                                                 "json_smoothed", "json_map"};
  return names;
}

/// What one input did: accepted, or refused with InvalidInputError.
struct FuzzOutcome {
  bool refused = false;
  std::string file;     ///< InvalidInputError::file() when refused
  std::string message;  ///< InvalidInputError::what() when refused
};

namespace detail {

/// A private temporary folder for the mesh inputs (removed at exit).
inline const std::string& temp_dir() {
  static std::string dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/xparam-fuzz-XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (!mkdtemp(buf.data())) throw std::runtime_error("fuzz: cannot create a temporary folder");
    std::string d(buf.data());
    static struct Cleanup {
      std::string d;
      ~Cleanup() {
        for (const char* ext : {"off", "obj", "ply", "stl"})
          std::remove((d + "/input." + ext).c_str());
        rmdir(d.c_str());
      }
    } cleanup{d};
    return d;
  }();
  return dir;
}

// Runs f; InvalidInputError (the documented reaction to bad input) is swallowed and reported
// in the outcome.
template <typename F>
FuzzOutcome expect_valid_or_invalid_input(F&& f) {
  FuzzOutcome out;
  try {
    f();
    if (std::getenv("XPARAM_FUZZ_VERBOSE")) std::fprintf(stderr, "xparam-fuzz: accepted\n");
  } catch (const InvalidInputError& e) {
    out.refused = true;
    out.file = e.file();
    out.message = e.what();
    if (std::getenv("XPARAM_FUZZ_VERBOSE"))
      std::fprintf(stderr, "xparam-fuzz: refused: %s\n", e.what());
  }
  return out;
}

inline FuzzOutcome fuzz_mesh(const uint8_t* data, size_t size, const std::string& ext) {
  const std::string path = temp_dir() + "/input." + ext;
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!out) throw std::runtime_error("fuzz: cannot write " + path);
  }
  return expect_valid_or_invalid_input([&] { load_mesh(path, MeshLoadOptions()); });
}

// Parses the document as the stages do (the schema check first, then the typed reader inside
// parse_fields).
template <typename Read>
FuzzOutcome fuzz_json(const uint8_t* data, size_t size, const std::string& kind, int major,
                      Read&& read) {
  const std::string path = "fuzz-input." + kind + ".json";
  const std::string text(reinterpret_cast<const char*>(data), size);
  return expect_valid_or_invalid_input([&] {
    const json doc = parse_json_document(text, path, kind, major);
    parse_fields(path, [&] {
      read(doc, path);
      return 0;
    });
  });
}

}  // namespace detail

/// Feeds one input to target `name` (see fuzz_target_names). Returns on success or
/// InvalidInputError (which of the two: the outcome); any other exception propagates.
inline FuzzOutcome run_fuzz_target(const std::string& name, const uint8_t* data, size_t size) {
  using detail::fuzz_json;
  if (name.rfind("mesh_", 0) == 0) return detail::fuzz_mesh(data, size, name.substr(5));
  if (name == "json_skeleton")
    return fuzz_json(data, size, "skeleton", kSkeletonSchemaMajor,
                     [](const json& d, const std::string& p) { skeleton_from_json(d, p); });
  if (name == "json_parts")
    return fuzz_json(data, size, "parts", kPartsSchemaMajor,
                     [](const json& d, const std::string& p) { segmentation_from_json(d, p); });
  if (name == "json_match") {
    const FuzzContext& c = fuzz_context();
    return fuzz_json(data, size, "match", kMatchSchemaMajor,
                     [&](const json& d, const std::string& p) {
                       skeleton_match_from_json(d, p, c.source_skeleton, c.target_skeleton);
                     });
  }
  if (name == "json_embedding")
    return fuzz_json(data, size, "embedding", kEmbeddingSchemaMajor,
                     [](const json& d, const std::string& p) { embedding_from_json(d, p); });
  if (name == "json_partmap")
    return fuzz_json(data, size, "partmap", kPartMapSchemaMajor,
                     [](const json& d, const std::string& p) { partmap_from_json(d, p); });
  if (name == "json_smoothed")
    return fuzz_json(data, size, "smoothed", kSmoothedSchemaMajor,
                     [](const json& d, const std::string& p) { smoothed_from_json(d, p); });
  if (name == "json_map") {
    const FuzzContext& c = fuzz_context();
    // As the reproject/evaluate stages read map.json, and as evaluate reads a ground-truth map
    // (target_face -1 allowed).
    // Refused if either reading refuses it (the first refusal is reported).
    const FuzzOutcome stage =
        fuzz_json(data, size, "map", kMapSchemaMajor, [&](const json& d, const std::string& p) {
          surface_map_from_json(d, p, c.source_vertices, c.target_mesh);
        });
    const FuzzOutcome truth =
        fuzz_json(data, size, "map", kMapSchemaMajor, [&](const json& d, const std::string& p) {
          surface_map_from_json(d, p, c.source_vertices, c.target_mesh, true);
        });
    return stage.refused ? stage : truth;
  }
  throw std::invalid_argument("run_fuzz_target: unknown target \"" + name + "\"");
}

}  // namespace fuzz
}  // namespace xparam
