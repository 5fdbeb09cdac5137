#include "common/cotangent_laplacian.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/errors.h"

namespace xparam {
namespace {

void require_finite(const Eigen::MatrixXd& V, const char* fn) {
  if (!V.allFinite()) throw AlgorithmError(std::string(fn) + ": vertex positions are not finite");
}

void require_valid_faces(const Eigen::MatrixXi& F, Eigen::Index nv, const char* fn) {
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= nv))
    throw AlgorithmError(std::string(fn) + ": face index out of range");
}

// Clamped cotangent of the angle between u and v.
double clamped_cot(const Eigen::Vector3d& u, const Eigen::Vector3d& v, const CotangentOptions& o) {
  const double lu = u.norm(), lv = v.norm();
  if (!(lu > 0) || !(lv > 0)) return 0.0;
  const double d = u.dot(v);
  const double c = u.cross(v).norm();
  double cot;
  if (c <= 1e-300 * lu * lv || c == 0.0)
    cot = d >= 0 ? o.max_cot : o.min_cot;  // angle 0 or pi
  else
    cot = d / c;
  if (!std::isfinite(cot)) cot = d >= 0 ? o.max_cot : o.min_cot;
  return std::clamp(cot, o.min_cot, o.max_cot);
}

}  // namespace

Eigen::MatrixXd cotangent_angles(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                 const CotangentOptions& options) {
  require_finite(V, "cotangent_angles");
  require_valid_faces(F, V.rows(), "cotangent_angles");
  Eigen::MatrixXd C(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = V.row(F(f, k));
      const Eigen::Vector3d a = V.row(F(f, (k + 1) % 3));
      const Eigen::Vector3d b = V.row(F(f, (k + 2) % 3));
      C(f, k) = clamped_cot(a - p, b - p, options);
    }
  }
  return C;
}

Eigen::SparseMatrix<double> cotangent_laplacian(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                                const CotangentOptions& options) {
  const Eigen::MatrixXd C = cotangent_angles(V, F, options);
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(F.rows()) * 12);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
      const double w = 0.5 * C(f, k);
      trip.emplace_back(i, j, w);
      trip.emplace_back(j, i, w);
      trip.emplace_back(i, i, -w);
      trip.emplace_back(j, j, -w);
    }
  }
  Eigen::SparseMatrix<double> L(V.rows(), V.rows());
  L.setFromTriplets(trip.begin(), trip.end());
  return L;
}

Eigen::VectorXd mixed_voronoi_areas(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  require_finite(V, "mixed_voronoi_areas");
  require_valid_faces(F, V.rows(), "mixed_voronoi_areas");
  Eigen::VectorXd A = Eigen::VectorXd::Zero(V.rows());
  CotangentOptions raw;
  raw.min_cot = -1e300;
  raw.max_cot = 1e300;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int idx[3] = {F(f, 0), F(f, 1), F(f, 2)};
    const Eigen::Vector3d p[3] = {V.row(idx[0]), V.row(idx[1]), V.row(idx[2])};
    const double area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (!(area > 0)) continue;
    int obtuse = -1;
    for (int k = 0; k < 3; ++k)
      if ((p[(k + 1) % 3] - p[k]).dot(p[(k + 2) % 3] - p[k]) < 0) obtuse = k;
    if (obtuse >= 0) {
      for (int k = 0; k < 3; ++k) A[idx[k]] += (k == obtuse ? 0.5 : 0.25) * area;
      continue;
    }
    // Voronoi: vertex k gets (|e_kj|^2 cot(angle at l) + |e_kl|^2 cot(angle at j)) / 8.
    for (int k = 0; k < 3; ++k) {
      const int j = (k + 1) % 3, l = (k + 2) % 3;
      const double cot_l = clamped_cot(p[k] - p[l], p[j] - p[l], raw);
      const double cot_j = clamped_cot(p[k] - p[j], p[l] - p[j], raw);
      A[idx[k]] +=
          ((p[j] - p[k]).squaredNorm() * cot_l + (p[l] - p[k]).squaredNorm() * cot_j) / 8.0;
    }
  }
  return A;
}

}  // namespace xparam
