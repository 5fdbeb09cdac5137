// A 3D triangle laid out in its own plane, and the singular values of 2x2 maps: the pieces of
// every per-triangle distortion measure (evaluate's metrics, embed's twist search, the chart
// untangler's reference shapes).
#pragma once

#include <Eigen/Dense>

namespace xparam {

/// Triangle (a, b, c) laid out isometrically in the plane: the 2 by 2 matrix whose columns are
/// b - a and c - a in an orthonormal frame of its plane (first axis along b - a, so the matrix is
/// upper triangular with a positive diagonal: counter-clockwise, determinant = doubled area).
/// A degenerate triangle (zero edge b - a or zero area) gives the zero matrix.
Eigen::Matrix2d triangle_frame(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c);

/// Singular values sigma1 >= sigma2 >= 0 of the 2 by 2 matrix M.
void singular_values_2x2(const Eigen::Matrix2d& M, double* sigma1, double* sigma2);

}  // namespace xparam
