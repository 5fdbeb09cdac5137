// Axis-aligned bounding-box tree over the faces of a triangle mesh, for closest-point queries.
//
// Build: O(F log F) (median split along the longest centroid extent, at most 4 faces a leaf).
// Query: expected O(log F) (depth-first, nearer child first, pruned by box distance). The tree
// keeps its own copy of the triangle corners, so the mesh may go away after construction.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "common/mesh.h"

namespace xparam {

/// Result of a closest-point query.
struct ClosestPoint {
  int face = -1;                                   ///< closest face (-1: empty tree)
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();  ///< for the face's corners F(face, 0..2)
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double sq_distance = 0.0;  ///< squared distance from the query to `point`
};

class AabbTree {
 public:
  AabbTree() = default;
  /// V  #V by 3 vertex positions; F  #F by 3 vertex indices.
  AabbTree(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) { build(V, F); }
  explicit AabbTree(const Mesh& mesh) { build(mesh.V, mesh.F); }

  void build(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

  int num_faces() const { return static_cast<int>(faces_.size()); }
  bool empty() const { return faces_.empty(); }

  /// Closest point on the mesh surface to `q`. Exact ties (equal squared distance) go to the
  /// lowest face index, so the answer does not depend on the tree layout.
  ClosestPoint closest_point(const Eigen::Vector3d& q) const;
  /// The same, warm-started from `hint_face` (e.g. the answer for a nearby previous query): the
  /// distance to that face bounds the search from the start. Same answer, often faster.
  ClosestPoint closest_point(const Eigen::Vector3d& q, int hint_face) const;
  /// Closest points of the rows of `Q` (#Q by 3), on `threads` threads (0: all cores). The
  /// result does not depend on the thread count.
  std::vector<ClosestPoint> closest_points(const Eigen::MatrixXd& Q, int threads = 0) const;

  /// Squared distance from `q` to face `f` (with its closest point and barycentrics).
  ClosestPoint face_distance(const Eigen::Vector3d& q, int f) const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int right = -1;  ///< inner node: index of the right child (the left child is this + 1)
    int begin = 0;   ///< leaf: range [begin, end) into faces_; inner node: begin == end
    int end = 0;
  };
  struct Item {  ///< a face and its centroid, while building
    Eigen::Vector3d centroid;
    int face;
  };
  int build_node(int begin, int end, std::vector<Item>& items, int depth);
  void search(const Eigen::Vector3d& q, ClosestPoint& best) const;

  std::vector<Node> nodes_;
  std::vector<int> faces_;                     ///< face ids in leaf order
  std::vector<Eigen::Vector3d> corners_;       ///< 3 corners per face, in leaf order
  std::vector<int> slot_of_face_;              ///< face id -> position in faces_
  std::vector<Eigen::Vector3d> unit_normals_;  ///< per face in leaf order (zero if degenerate)
  int max_depth_ = 0;
};

}  // namespace xparam
