// Helpers shared by the unit tests: temporary folders, paths to data.
#pragma once

#include <cstdint>
#include <string>

#include "common/mesh.h"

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

}  // namespace xparam::testing
