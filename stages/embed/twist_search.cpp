#include "stages/embed/twist_search.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/errors.h"
#include "common/locate_in_triangulation.h"
#include "common/triangle_frame.h"

namespace xparam {
namespace {

constexpr double kPi = 3.14159265358979323846;

double triangle_area(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return 0.5 * (b - a).cross(c - a).norm();
}

// Symmetric Dirichlet energy of the affine map from triangle (a, b, c) scaled by `scale` to
// (p, q, r): sigma1^2 + sigma2^2 + 1/sigma1^2 + 1/sigma2^2 over the singular values of the map
// (evaluate's definition); 4 for an isometry, `cap` at most (also for degenerate triangles).
double symmetric_dirichlet(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                           const Eigen::Vector3d& c, const Eigen::Vector3d& p,
                           const Eigen::Vector3d& q, const Eigen::Vector3d& r, double scale,
                           double cap) {
  const Eigen::Matrix2d Q = scale * triangle_frame(a, b, c), P = triangle_frame(p, q, r);
  if (!(Q.determinant() > 0) || !(P.determinant() > 0)) return cap;
  double s1 = 0, s2 = 0;
  singular_values_2x2(P * Q.inverse(), &s1, &s2);
  if (!(s1 * s2 > 1e-6)) return cap;
  return std::min(s1 * s1 + s2 * s2 + 1 / (s1 * s1) + 1 / (s2 * s2), cap);
}

}  // namespace

Eigen::MatrixXd rotate_uv(const Eigen::MatrixXd& uv, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  Eigen::MatrixXd out(uv.rows(), 2);
  for (Eigen::Index i = 0; i < uv.rows(); ++i) {
    out(i, 0) = c * uv(i, 0) - s * uv(i, 1);
    out(i, 1) = s * uv(i, 0) + c * uv(i, 1);
  }
  return out;
}

TwistSearchResult twist_search(const PartMesh& source, const Eigen::MatrixXd& source_uv,
                               const PartMesh& target, const Eigen::MatrixXd& target_uv,
                               const TwistSearchOptions& o) {
  const std::string who = "twist_search";
  if (source_uv.rows() != source.num_vertices() || source_uv.cols() != 2)
    throw InvalidInputError(who, who + ": source uv must be #V by 2 of the source part");
  if (target_uv.rows() != target.num_vertices() || target_uv.cols() != 2)
    throw InvalidInputError(who, who + ": target uv must be #V by 2 of the target part");
  if (!(o.max_angle >= 0 && o.max_angle <= 180))
    throw InvalidInputError(who, who + ": max_angle must be in [0, 180]");
  if (!(o.step > 0)) throw InvalidInputError(who, who + ": step must be > 0");
  if (!(o.min_gain >= 0)) throw InvalidInputError(who, who + ": min_gain must be >= 0");
  if (!(o.energy_cap > 4)) throw InvalidInputError(who, who + ": energy_cap must be > 4");
  TwistSearchResult res;
  const int ns = source.num_real_vertices;
  if (ns == 0 || source.num_real_faces == 0 || target.num_faces() == 0) return res;

  // Scale so that the source part has the target part's area (real faces only).
  double as = 0, at = 0;
  for (int f = 0; f < source.num_real_faces; ++f)
    as += triangle_area(source.mesh.V.row(source.mesh.F(f, 0)).transpose(),
                        source.mesh.V.row(source.mesh.F(f, 1)).transpose(),
                        source.mesh.V.row(source.mesh.F(f, 2)).transpose());
  for (int f = 0; f < target.num_real_faces; ++f)
    at += triangle_area(target.mesh.V.row(target.mesh.F(f, 0)).transpose(),
                        target.mesh.V.row(target.mesh.F(f, 1)).transpose(),
                        target.mesh.V.row(target.mesh.F(f, 2)).transpose());
  if (!(as > 0) || !(at > 0)) return res;
  const double scale = std::sqrt(at / as);

  TriangleLocator locator(target_uv, target.mesh.F, /*convex=*/true);
  std::vector<int> hint(static_cast<size_t>(ns), -1);
  Eigen::MatrixXd image(ns, 3);
  auto energy = [&](double angle) {
    const double c = std::cos(-angle), s = std::sin(-angle);
    for (int i = 0; i < ns; ++i) {
      const Eigen::Vector2d p(c * source_uv(i, 0) - s * source_uv(i, 1),
                              s * source_uv(i, 0) + c * source_uv(i, 1));
      const PointLocation loc = locator.locate(p, hint[static_cast<size_t>(i)]);
      hint[static_cast<size_t>(i)] = loc.face;
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k)
        x += loc.bary[k] * target.mesh.V.row(target.mesh.F(loc.face, k)).transpose();
      image.row(i) = x.transpose();
    }
    double sum = 0, wsum = 0;
    for (int f = 0; f < source.num_real_faces; ++f) {
      const int a = source.mesh.F(f, 0), b = source.mesh.F(f, 1), cc = source.mesh.F(f, 2);
      if (a >= ns || b >= ns || cc >= ns) continue;
      const Eigen::Vector3d pa = source.mesh.V.row(a).transpose(),
                            pb = source.mesh.V.row(b).transpose(),
                            pc = source.mesh.V.row(cc).transpose();
      const double w = triangle_area(pa, pb, pc);
      sum += w * symmetric_dirichlet(pa, pb, pc, image.row(a).transpose(), image.row(b).transpose(),
                                     image.row(cc).transpose(), scale, o.energy_cap);
      wsum += w;
    }
    ++res.evaluations;
    return wsum > 0 ? sum / wsum : 0.0;
  };

  const double deg = kPi / 180;
  res.energy_at_zero = energy(0);
  // Each scan walks from the triangles found at angle 0 (the walk hints follow the rotation).
  const std::vector<int> hint_at_zero = hint;
  double best = 0, best_e = res.energy_at_zero;
  // Coarse scan outward from 0, both ways.
  for (int sign : {1, -1}) {
    hint = hint_at_zero;
    for (double a = o.step; a <= o.max_angle + 1e-9; a += o.step) {
      const double e = energy(sign * a * deg);
      if (e < best_e - 1e-12) {
        best_e = e;
        best = sign * a;
      }
    }
  }
  // Refine around the coarse minimum.
  hint = hint_at_zero;
  const double fine = o.step / 4;
  const double centre = best;
  for (double d = -3 * fine; d <= 3 * fine + 1e-9; d += fine) {
    const double a = centre + d;
    if (d == 0 || std::abs(a) > o.max_angle + 1e-9) continue;
    const double e = energy(a * deg);
    if (e < best_e - 1e-12) {
      best_e = e;
      best = a;
    }
  }
  res.best_angle = best * deg;
  res.energy = best_e;
  const bool interior = !o.interior_only || std::abs(best) < o.max_angle - o.step / 2;
  if (best != 0 && interior && best_e < (1 - o.min_gain) * res.energy_at_zero) {
    res.applied = true;
    res.angle = best * deg;
  }
  return res;
}

}  // namespace xparam
