#include "common/l2_stretch.h"

#include <algorithm>
#include <cmath>

namespace xparam {

double triangle_l2_stretch(const Eigen::Vector3d& q0, const Eigen::Vector3d& q1,
                           const Eigen::Vector3d& q2, const Eigen::Vector2d& p0,
                           const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) {
  const double s1 = p0.x(), t1 = p0.y(), s2 = p1.x(), t2 = p1.y(), s3 = p2.x(), t3 = p2.y();
  const double two_a = (s2 - s1) * (t3 - t1) - (s3 - s1) * (t2 - t1);
  if (!(two_a > 0)) return kInfiniteStretch;
  const Eigen::Vector3d Ss = (q0 * (t2 - t3) + q1 * (t3 - t1) + q2 * (t1 - t2)) / two_a;
  const Eigen::Vector3d St = (q0 * (s3 - s2) + q1 * (s1 - s3) + q2 * (s2 - s1)) / two_a;
  const double v = std::sqrt(0.5 * (Ss.squaredNorm() + St.squaredNorm()));
  return std::isfinite(v) ? v : kInfiniteStretch;
}

StretchResult l2_stretch(const Eigen::MatrixXd& V, const Eigen::MatrixXd& uv,
                         const Eigen::MatrixXi& F) {
  StretchResult r;
  const int nf = static_cast<int>(F.rows()), nv = static_cast<int>(V.rows());
  Eigen::VectorXd area3(nf);
  double a3 = 0, a2 = 0;
  r.face.resize(nf);
  for (int f = 0; f < nf; ++f) {
    const int i = F(f, 0), j = F(f, 1), k = F(f, 2);
    const Eigen::Vector3d q0 = V.row(i).transpose(), q1 = V.row(j).transpose(),
                          q2 = V.row(k).transpose();
    const Eigen::Vector2d p0 = uv.row(i).transpose(), p1 = uv.row(j).transpose(),
                          p2 = uv.row(k).transpose();
    area3[f] = 0.5 * (q1 - q0).cross(q2 - q0).norm();
    a3 += area3[f];
    a2 += 0.5 * std::abs((p1 - p0).x() * (p2 - p0).y() - (p2 - p0).x() * (p1 - p0).y());
    r.face[f] = triangle_l2_stretch(q0, q1, q2, p0, p1, p2);
  }
  r.normalization = (a3 > 0 && a2 > 0) ? std::sqrt(a2 / a3) : 1.0;
  double max_finite = 0;
  for (int f = 0; f < nf; ++f) {
    if (r.face[f] >= kInfiniteStretch) {
      ++r.infinite_faces;
    } else {
      r.face[f] *= r.normalization;
      max_finite = std::max(max_finite, r.face[f]);
    }
  }
  if (max_finite <= 0) max_finite = 1;
  Eigen::VectorXd num = Eigen::VectorXd::Zero(nv), den = Eigen::VectorXd::Zero(nv);
  double tn = 0, td = 0;
  for (int f = 0; f < nf; ++f) {
    const double s = r.face[f] >= kInfiniteStretch ? max_finite : r.face[f];
    const double c = area3[f] * s * s;
    tn += c;
    td += area3[f];
    for (int k = 0; k < 3; ++k) {
      num[F(f, k)] += c;
      den[F(f, k)] += area3[f];
    }
  }
  r.vertex.resize(nv);
  for (int i = 0; i < nv; ++i) r.vertex[i] = den[i] > 0 ? std::sqrt(num[i] / den[i]) : 1.0;
  r.l2 = td > 0 ? std::sqrt(tn / td) : 1.0;
  return r;
}

}  // namespace xparam
