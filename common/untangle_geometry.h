// What the untangling steps (untangle_map, untangle_in_charts, relocate_corners_jointly) derive
// from the two meshes alone: built once per map and shared, instead of once per step and pass
// (on the 19k tosca horse the mean-value weights alone took 84 ms of a one-thread reproject
// profile, built four times).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <vector>

#include "common/mean_value_weights.h"
#include "common/mesh.h"
#include "common/vertex_faces.h"

namespace xparam {

/// Per face of F (#F by 3): the face across side k (the edge F(f, k), F(f, k + 1)), or -1 where
/// the edge is open or has more than two faces.
std::vector<std::array<int, 3>> face_adjacency(const Eigen::MatrixXi& F);

struct UntangleGeometry {
  UntangleGeometry(const Mesh& source, const Mesh& target);
  EdgeWeights weights;                     ///< source mean-value weights, rows summing to 1
  VertexFaces source_faces, target_faces;  ///< faces around each vertex
  std::vector<std::array<int, 3>> target_adjacency;  ///< face_adjacency(target.F)
  double target_mean_edge = 0;                       ///< mean_edge_length(target)
  int source_vertices = 0, source_faces_count = 0, target_faces_count = 0;
  /// True if it was built for meshes of these sizes (a cheap guard against mixing maps up).
  bool fits(const Mesh& source, const Mesh& target) const {
    return source.num_vertices() == source_vertices && source.num_faces() == source_faces_count &&
           target.num_faces() == target_faces_count;
  }
};

}  // namespace xparam
