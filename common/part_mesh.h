// The local mesh of one part on one side: the part's faces cut out of the global mesh, every
// boundary loop except the open one closed by a fan over one temporary vertex, so that the
// result is a topological disk whose only boundary is the open loop (thesis §3.3-3.4).
#pragma once

#include <string>
#include <vector>

#include "common/mesh.h"
#include "common/parts.h"

namespace xparam {

struct PartMesh {
  /// V: #local by 3 positions (temporary vertices at their loop's centroid); F: #local faces by 3,
  /// counter-clockwise from outside. Real vertices come first, in ascending global id; then one
  /// temporary vertex per closed loop, in loop order. Faces: the part's faces in the order of
  /// PartSide::faces (corners in the global order), then the fans, loop by loop.
  Mesh mesh;
  std::vector<int> global_vertex;   ///< #local: global vertex id, -1 for a temporary vertex
  std::vector<int> temporary_loop;  ///< #local: PartSide::boundaries index it fills, or -1
  std::vector<int> global_face;     ///< #local faces: global face id, -1 for a fan triangle
  std::vector<int> circle;          ///< local ids of the open loop, in loop order
  int open_loop = -1;               ///< PartSide::boundaries index of the open loop
  int num_real_vertices = 0;
  int num_real_faces = 0;

  int num_vertices() const { return mesh.num_vertices(); }
  int num_faces() const { return mesh.num_faces(); }
  bool is_temporary(int local) const { return global_vertex[static_cast<size_t>(local)] < 0; }
  /// Local id of a global vertex, or -1 if it is not in the part (binary search).
  int local_vertex(int global) const;
};

/// Builds the local disk of `side` on `mesh`. Checks that the faces are in range, that every
/// boundary loop of the face set is listed exactly once in side.boundaries with the orientation
/// of the part's boundary half-edges, that no vertex is on two loops (or twice on one), that
/// exactly one loop is open, and that the closed result is a disk (Euler characteristic 1,
/// manifold). Throws InvalidInputError(file, where + ": <problem>") otherwise.
PartMesh build_part_mesh(const Mesh& mesh, const PartSide& side, const std::string& file,
                         const std::string& where);

}  // namespace xparam
