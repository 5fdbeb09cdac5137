// Helpers shared by the unit tests: temporary folders, paths to data.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/mesh.h"
#include "common/parts.h"

namespace xparam::testing {

/// A fresh empty folder under the system temp dir, removed at exit.
std::string temp_dir(const std::string& tag);
/// Writes `content` to `dir/name` and returns the path.
std::string write_text(const std::string& dir, const std::string& name, const std::string& content);
/// examples/data/<name> if it exists (run scripts/fetch-examples.sh), else "".
std::string example_mesh(const std::string& name);
/// ../shared/data/<rel> next to the repository (or $XPARAM_SHARED_DATA/<rel>) if it exists, else "".
std::string shared_data(const std::string& rel);
/// Path of an executable built from stages/ (bin/xparam-<stage>).
std::string stage_binary(const std::string& stage);
/// Runs a shell command, returns its exit status; stdout+stderr go to `output`.
int run_command(const std::string& command, std::string* output = nullptr);
/// An axis-aligned cube of side 1 centred at the origin (8 vertices, 12 faces), outward.
Mesh unit_cube();
/// Icosahedron subdivided `level` times (20 * 4^level faces), projected to the sphere of the
/// given radius, each vertex's radius then scaled by 1 + bumps * u, u uniform in [-1, 1]
/// (seeded; so that exact distance ties are rare); outward.
Mesh icosphere(int level, double radius = 1.0, double bumps = 0.0, uint64_t seed = 1);
/// Boundary loops of a face subset of m, each in the order of the subset's boundary half-edges
/// (subset on the left), starting at its smallest vertex; loops ordered by that vertex.
std::vector<std::vector<int>> boundary_loops(const Mesh& m, const std::vector<int>& faces);
/// A part side from a face subset: its boundary loops, loop `open` open, the others closed.
PartSide make_side(const Mesh& m, std::vector<int> faces, int open = 0);

}  // namespace xparam::testing
