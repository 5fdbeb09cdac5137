// Points on triangles: closest point on a triangle and barycentric coordinates.
#pragma once

#include <Eigen/Dense>

namespace xparam {

/// Closest point to `p` on the (closed, solid) triangle a, b, c. Returns the point and writes its
/// barycentric coordinates (for a, b, c; non-negative, summing to 1) to `bary` if not null.
/// Degenerate (zero-area) triangles are handled as the union of their edges.
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                          Eigen::Vector3d* bary = nullptr);

/// Barycentric coordinates of the orthogonal projection of `p` onto the plane of a, b, c (may be
/// negative when the projection falls outside the triangle; they sum to 1). Returns (1/3, 1/3,
/// 1/3) for a degenerate triangle.
Eigen::Vector3d barycentric_coordinates(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// Closest point to `p` on the segment a-b; writes the parameter t in [0,1] (point = a + t (b-a)).
Eigen::Vector3d closest_point_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                         const Eigen::Vector3d& b, double* t = nullptr);

}  // namespace xparam
