#include "common/triangle_frame.h"

#include <cmath>

namespace xparam {

Eigen::Matrix2d triangle_frame(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  const Eigen::Vector3d u = b - a, v = c - a;
  const double lu = u.norm();
  const Eigen::Vector3d n = u.cross(v);
  Eigen::Matrix2d R = Eigen::Matrix2d::Zero();
  if (!(lu > 0) || !(n.norm() > 0)) return R;
  const Eigen::Vector3d e1 = u / lu;
  const Eigen::Vector3d e2 = n.normalized().cross(e1);
  R << lu, v.dot(e1), 0.0, v.dot(e2);
  return R;
}

void singular_values_2x2(const Eigen::Matrix2d& M, double* sigma1, double* sigma2) {
  const double a = M(0, 0), b = M(0, 1), c = M(1, 0), d = M(1, 1);
  const double e = 0.5 * (a + d), f = 0.5 * (a - d), g = 0.5 * (c + b), h = 0.5 * (c - b);
  const double q = std::hypot(e, h), r = std::hypot(f, g);
  *sigma1 = q + r;
  *sigma2 = std::abs(q - r);
}

}  // namespace xparam
