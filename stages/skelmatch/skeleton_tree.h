// A skeleton seen as a rooted tree, with the queries the matcher needs: tree distances and
// paths, medians of node triples, vertex weights, and conversion of points on node paths to
// (branch, arc length) coordinates.
#pragma once

#include <Eigen/Dense>
#include <map>
#include <utility>
#include <vector>

#include "common/skeleton.h"
#include "common/skeleton_match.h"

namespace xparam::skelmatch {

class SkeletonTree {
 public:
  /// Uses the skeleton's own edges when it is a tree, otherwise a shortest-path spanning tree
  /// from node 0 (so paths are unique). The skeleton must be connected (see
  /// validate_skeleton_for_matching) and outlive this object.
  ///
  /// Lengths (distances, path lengths, arc fractions) are measured on a copy of each branch
  /// polyline smoothed `smoothing` times ((p[i-1] + 2 p[i] + p[i+1]) / 4, ends fixed), so that
  /// zig-zagging chains of a noisy skeleton do not look longer than they are.
  explicit SkeletonTree(const Skeleton& skeleton, int smoothing = 0);

  const Skeleton& skeleton() const { return *s_; }
  int size() const { return static_cast<int>(parent_.size()); }
  const Eigen::Vector3d& position(int v) const {
    return s_->nodes[static_cast<size_t>(v)].position;
  }

  /// Length of the tree path between a and b.
  double distance(int a, int b) const;
  /// Nodes of the tree path from a to b, both included.
  std::vector<int> path(int a, int b) const;
  /// Lowest common ancestor (tree rooted at node 0 or the spanning tree root).
  int lca(int a, int b) const;
  /// The node where the paths between a, b and c meet.
  int median(int a, int b, int c) const;
  /// Tree neighbours of v, ascending.
  const std::vector<int>& neighbours(int v) const { return adj_[static_cast<size_t>(v)]; }

  /// Surface-vertex weight of each node (vertex counts; 1 per node when the skeleton has no
  /// vertex map) and their total.
  const std::vector<double>& weights() const { return w_; }
  double total_weight() const { return total_w_; }
  /// Vertex-weighted mean tree distance from v to all nodes.
  double mean_distance(int v) const { return mean_dist_[static_cast<size_t>(v)]; }
  /// The node with the smallest mean distance (the body centre; ties: smallest id).
  int centre() const { return centre_; }
  /// D: the longest tree path, measured.
  double D() const { return D_; }
  /// Median of the positive node radii (0 when there are none).
  double median_radius() const { return median_radius_; }

  /// The coordinate of node v: its first branch (lowest id) and arc length there.
  SkeletonPoint node_point(int v) const;
  /// The point at `fraction` (0..1) of the arc length along a node path.
  SkeletonPoint point_on_path(const std::vector<int>& path, double fraction) const;
  /// The point at (measured) arc length `arc` along a node path (clamped).
  SkeletonPoint point_at_arc(const std::vector<int>& path, double arc) const;
  /// Measured arc length of a node path.
  double path_length(const std::vector<int>& path) const;
  /// Measured length of the edge a-b.
  double edge_length(int a, int b) const;
  /// Measured length of a branch.
  double branch_length(int branch) const;

 private:
  const Skeleton* s_;
  std::vector<std::vector<int>> adj_;
  std::vector<int> parent_;
  std::vector<int> depth_;
  std::vector<double> root_dist_;
  std::vector<double> w_;
  double total_w_ = 0;
  std::vector<double> mean_dist_;
  int centre_ = 0;
  double D_ = 0;
  double median_radius_ = 0;
  std::vector<SkeletonPoint> node_point_;
  std::vector<Eigen::Vector3d> smooth_;  ///< node positions used for measuring lengths
  /// (min node, max node) -> (branch id, index k of the edge nodes[k], nodes[k+1]).
  std::map<std::pair<int, int>, std::pair<int, int>> edge_branch_;
};

}  // namespace xparam::skelmatch
