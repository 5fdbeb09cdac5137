// A bounding-volume hierarchy over the triangles of a mesh for inside/outside tests (ray parity)
// and closest-point queries. Used by the skeleton methods and their post-processing.
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace xparam {

class TriangleBvh {
 public:
  /// V #V by 3 positions, F #F by 3 vertex indices. The mesh should be closed for contains().
  TriangleBvh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

  /// True if p is inside the closed surface: majority vote of the crossing parity of three rays
  /// in fixed, non-axis-aligned directions (robust to rays grazing edges and vertices).
  bool contains(const Eigen::Vector3d& p) const;
  /// Number of triangles the ray p + s d (s > 0) crosses.
  int count_crossings(const Eigen::Vector3d& p, const Eigen::Vector3d& d) const;
  /// The first triangle crossed by the ray p + s d with s > s_min: returns s (infinity if none)
  /// and sets `face` (optional, -1 if none).
  double first_hit(const Eigen::Vector3d& p, const Eigen::Vector3d& d, double s_min,
                   int* face = nullptr) const;
  /// Squared distance from p to the surface; `closest` (optional) receives the closest point and
  /// `face` (optional) the face it lies on.
  double squared_distance(const Eigen::Vector3d& p, Eigen::Vector3d* closest = nullptr,
                          int* face = nullptr) const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int left = -1, right = -1;  ///< children (internal node) or -1
    int begin = 0, end = 0;     ///< range into order_ (leaf)
  };
  int build(int begin, int end);
  Eigen::MatrixXd V_;
  Eigen::MatrixXi F_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
  std::vector<Eigen::Vector3d> centroid_;
};

}  // namespace xparam
