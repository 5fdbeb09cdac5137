// Point location in a 2D triangulation: a visibility walk from a hint triangle (the previous
// answer for the same query point, O(1) steps when points move little), with a uniform grid of
// triangle bounding boxes as the fallback when there is no hint or the walk fails, and the
// closest point on the triangulation's boundary for points outside it.
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace xparam {

/// Where a point lies in the triangulation.
struct PointLocation {
  int face = -1;                  ///< triangle index (always valid for a non-empty triangulation)
  Eigen::Vector3d bary{1, 0, 0};  ///< barycentric coordinates w.r.t. F(face, 0..2), sum 1, >= 0
  bool inside = true;   ///< false: outside; face/bary then give the closest boundary point
  double distance = 0;  ///< 0 inside, else the distance to that closest point
};

/// Work counters (cumulative over all queries).
struct LocatorStats {
  long long queries = 0;
  long long walk_steps = 0;
  long long grid_queries = 0;  ///< queries answered (or retried) through the grid
  long long outside = 0;
};

class TriangleLocator {
 public:
  /// uv: #V by 2 positions, F: #F by 3 triangles, counter-clockwise, not overlapping (a valid
  /// embedding). Builds the triangle adjacency; a grid of about `cells_per_triangle` * #F cells
  /// is built when first needed. `convex`: the triangulated domain is convex (a disk embedding
  /// with its boundary on a circle), so a walk that leaves through a boundary edge proves the
  /// point outside and the grid is skipped for it. Copies what it needs.
  TriangleLocator(const Eigen::MatrixXd& uv, const Eigen::MatrixXi& F, bool convex = false,
                  double cells_per_triangle = 1.0);

  /// Moves the vertices (same triangulation, still a valid embedding); the adjacency is kept
  /// and the grid is rebuilt when it is next needed. uv: #V by 2.
  void update_positions(const Eigen::MatrixXd& uv);

  /// Locates p, starting the walk at `hint` (a triangle index; -1 or out of range: use the grid).
  /// A point on an edge or a vertex belongs to any triangle that contains it (barycentric
  /// coordinates >= -1e-12, then clamped and renormalised).
  PointLocation locate(const Eigen::Vector2d& p, int hint = -1);

  const LocatorStats& stats() const { return stats_; }
  int num_faces() const { return static_cast<int>(F_.rows()); }

 private:
  Eigen::Vector3d barycentric(int f, const Eigen::Vector2d& p) const;
  // 1: found, 0: failed (step limit, degenerate triangle), -1: left through a boundary edge.
  int walk(const Eigen::Vector2d& p, int start, PointLocation* out);
  bool grid_search(const Eigen::Vector2d& p, PointLocation* out);
  PointLocation closest_on_boundary(const Eigen::Vector2d& p) const;
  void build_grid();

  Eigen::MatrixXd uv_;
  Eigen::MatrixXi F_;
  Eigen::MatrixXi neighbor_;  // #F by 3: triangle across the edge opposite corner k, or -1
  std::vector<std::pair<int, int>> boundary_edges_;  // (face, corner opposite the edge)
  Eigen::Vector2d lo_, cell_size_;
  int nx_ = 1, ny_ = 1;
  std::vector<int> cell_start_, cell_faces_;
  double cells_per_triangle_ = 1.0;
  bool grid_valid_ = false;
  bool convex_ = false;
  int max_steps_ = 0;
  LocatorStats stats_;
};

}  // namespace xparam
