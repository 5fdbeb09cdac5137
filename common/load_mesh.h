// Loading a mesh for the pipeline: read, validate with precise messages, and repair only what
// is unambiguous (face orientation, small holes), reporting every repair.
#pragma once

#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/mesh.h"
#include "common/mesh_io.h"

namespace xparam {

struct MeshLoadOptions {
  /// Split polygons with more than 3 corners into triangle fans (otherwise refuse them).
  bool triangulate = true;
  /// Make face orientation consistent across edges and outward (positive volume).
  bool repair_orientation = true;
  /// Fill boundary loops of at most `max_hole_edges` edges with a fan over an appended
  /// vertex (the loop's centroid). Original vertices keep indices 0..V-1 and original faces
  /// keep 0..F-1; the new vertices and faces are appended.
  bool fill_holes = true;
  int max_hole_edges = 100;
  /// Require one connected component.
  bool require_single_component = true;
  /// Require a closed surface after hole filling.
  bool require_closed = true;
};

/// What load_mesh found and changed.
struct MeshRepairReport {
  int file_vertices = 0;
  int file_faces = 0;
  int triangulated_polygons = 0;   ///< polygons split into triangles
  int reoriented_faces = 0;        ///< faces whose winding was reversed
  std::vector<int> filled_holes;   ///< edge count of each filled boundary loop
  int appended_vertices = 0;
  int appended_faces = 0;
  int zero_area_faces = 0;         ///< kept, but reported
  int genus = 0;
  bool changed() const {
    return triangulated_polygons || reoriented_faces || !filled_holes.empty();
  }
  json to_json() const;
  /// One line for the log, e.g. "re-oriented 108 faces; filled 2 holes (38, 38 edges)".
  std::string summary() const;
};

struct LoadedMesh {
  std::string path;
  std::string sha256;
  Mesh mesh;
  MeshRepairReport report;
  /// Per face of `mesh`: 1 if load_mesh reversed its winding, so that its corners are the file
  /// face's corners 0, 2, 1 (map.json's bary is in the file's corner order). Empty if no face
  /// was reversed; 0 for faces load_mesh appended (hole filling), which the file does not have.
  std::vector<char> reversed_faces;
  int original_vertices() const { return report.file_vertices; }
};

/// Reads, validates and repairs. Throws InvalidInputError("<path>: <problem>") for: missing or
/// empty file, unparsable or truncated data, non-finite coordinates, face indices out of range,
/// faces with repeated vertices, duplicate faces, unreferenced vertices, non-manifold edges or
/// vertices, several connected components, holes larger than the limit (or any hole when
/// filling is off), and orientation that cannot be made consistent (non-orientable).
LoadedMesh load_mesh(const std::string& path, const MeshLoadOptions& options = MeshLoadOptions());

/// The same checks and repairs on an in-memory soup (`name` appears in messages).
LoadedMesh validate_and_repair(const RawMesh& raw, const std::string& name,
                               const MeshLoadOptions& options = MeshLoadOptions());

}  // namespace xparam
