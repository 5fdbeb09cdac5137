// The final cross-parameterization: for every source vertex, its image on the target surface
// (schema xparam.map/1, see schemas/map.schema.json).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/mesh.h"

namespace xparam {

constexpr int kMapSchemaMajor = 1;

/// Image of every source vertex (of the repaired source mesh) on the repaired target mesh.
struct SurfaceMap {
  /// Target face of each source vertex's image. -1 = no image; allowed only where the reader
  /// was told so (ground truth), never in a map.json written by the pipeline.
  std::vector<int> target_face;
  /// Barycentric coordinates of the image for the corners F(target_face, 0..2) of the repaired
  /// target mesh (the file's order unless load_mesh re-oriented that face; map.json has the
  /// file's order for every face the file has, see the LoadedMesh overloads below).
  std::vector<Eigen::Vector3d> bary;
  /// Image positions (normally the barycentric combination of the face corners).
  std::vector<Eigen::Vector3d> position;
  int size() const { return static_cast<int>(target_face.size()); }
};

/// The map.json document: schema, counts, the three per-vertex arrays and `provenance`
/// (Provenance::to_json(); pass json::object() for none).
json surface_map_to_json(const SurfaceMap& map, int target_faces, const json& provenance);

/// Reads and validates a map.json document read from `path` for a source mesh with
/// `source_vertices` vertices and the target mesh `target`. Throws InvalidInputError(path, ...)
/// for: counts that disagree with the meshes, arrays of the wrong length, face ids out of range,
/// non-finite or malformed bary/position entries, bary not summing to 1 (within 1e-5).
/// With `target_face` + `bary` and no `position`, positions are computed; with `position` alone
/// each position is projected to the closest target point (AABB tree) for face and bary, and the
/// given positions are kept (so a position off the surface remains visible). With
/// `allow_missing`, target_face -1 marks a vertex without image (its other fields are ignored).
SurfaceMap surface_map_from_json(const json& doc, const std::string& path, int source_vertices,
                                 const Mesh& target, bool allow_missing = false);

/// The same for a target loaded by load_mesh, whose reversed faces (LoadedMesh::reversed_faces)
/// have their bary in the file's corner order in the document: these are the functions the
/// stages use, so that map.json's bary fits the target file as it is.
json surface_map_to_json(const SurfaceMap& map, const LoadedMesh& target, const json& provenance);
SurfaceMap surface_map_from_json(const json& doc, const std::string& path, int source_vertices,
                                 const LoadedMesh& target, bool allow_missing = false);

/// Barycentric weights of a point of `face` converted between the repaired mesh's corner order
/// and the file's (LoadedMesh::reversed_faces: a reversed face's corners are the file's 0, 2, 1;
/// the swap is its own inverse, so it converts both ways).
Eigen::Vector3d file_corner_order(const Eigen::Vector3d& bary, int face,
                                  const std::vector<char>& reversed_faces);

/// Position of barycentric point (face, bary) of `target`.
Eigen::Vector3d surface_point_position(const Mesh& target, int face, const Eigen::Vector3d& bary);

/// Map from a vertex-to-vertex correspondence: source vertex i -> target vertex
/// target_vertex[i] (-1: no image), as the lowest-index target face containing that vertex with
/// a unit barycentric vector. Throws AlgorithmError for a vertex id out of range.
SurfaceMap vertex_map_to_surface_map(const std::vector<int>& target_vertex, const Mesh& target);

/// The identity correspondence i -> i for i < min(n, target vertices), -1 beyond (e.g. for
/// hole-filling vertices appended by load_mesh).
SurfaceMap identity_surface_map(int source_vertices, int identical_vertices, const Mesh& target);

}  // namespace xparam
