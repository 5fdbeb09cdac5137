// L2 stretch of a parameterization (Sander, Snyder, Gortler, Hoppe 2001), per triangle, per
// vertex (thesis eqs. 3.4-3.5) and for the whole mesh.
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace xparam {

/// Stretch of the map from the parameter domain to the surface.
struct StretchResult {
  /// #F per-triangle L2 stretch sigma(T) = sqrt((Gamma^2 + gamma^2) / 2) (eq. 3.5), Gamma and
  /// gamma the singular values of the Jacobian of the map uv -> surface, multiplied by
  /// `normalization` (so a parameterization that is an isometry up to scale has 1 everywhere).
  /// A triangle with zero or negative parameter area (degenerate or flipped) gets `kInfinite`.
  Eigen::VectorXd face;
  /// #V per-vertex stretch sigma_i = sqrt(sum A(T) sigma(T)^2 / sum A(T)) over the triangles
  /// around vertex i (eq. 3.4), A = surface (3D) area; triangles with infinite stretch count as
  /// the largest finite triangle stretch of the mesh. Vertices in no triangle get 1.
  Eigen::VectorXd vertex;
  /// Sander's L2 norm of the whole map: sqrt(sum A(T) sigma(T)^2 / sum A(T)) with the same
  /// substitution (1 for an isometry up to scale; larger is worse).
  double l2 = 0;
  /// sqrt(parameter area / surface area): the factor applied to every stretch value.
  double normalization = 1;
  int infinite_faces = 0;  ///< triangles with non-positive parameter area
};

/// Stretch value reported for a triangle whose parameter area is not positive.
constexpr double kInfiniteStretch = 1e300;

/// V: #V by 3 surface positions, uv: #V by 2 parameter positions, F: #F by 3 (counter-clockwise
/// in uv for a valid, orientation-preserving parameterization).
StretchResult l2_stretch(const Eigen::MatrixXd& V, const Eigen::MatrixXd& uv,
                         const Eigen::MatrixXi& F);

/// Unnormalised L2 stretch of one triangle: q0..q2 surface corners, p0..p2 parameter corners.
/// Returns kInfiniteStretch if the parameter triangle has non-positive signed area.
double triangle_l2_stretch(const Eigen::Vector3d& q0, const Eigen::Vector3d& q1,
                           const Eigen::Vector3d& q2, const Eigen::Vector2d& p0,
                           const Eigen::Vector2d& p1, const Eigen::Vector2d& p2);

}  // namespace xparam
