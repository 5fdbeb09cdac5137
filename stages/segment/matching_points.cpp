#include "stages/segment/matching_points.h"

#include <algorithm>
#include <limits>

namespace xparam {
namespace {

Eigen::Vector3d perpendicular(const Eigen::Vector3d& d, const Eigen::Vector3d& n) {
  return d - d.dot(n) * n;
}

}  // namespace

int loop_vertex_toward(const Mesh& mesh, const std::vector<int>& loop,
                       const Eigen::Vector3d& centre, const Eigen::Vector3d& normal,
                       const Eigen::Vector3d& direction) {
  const Eigen::Vector3d n = normal.normalized();
  Eigen::Vector3d r = perpendicular(direction, n);
  if (r.norm() > 0) r.normalize();
  int best = -1;
  double best_cos = -std::numeric_limits<double>::infinity();
  for (int v : loop) {
    Eigen::Vector3d u = perpendicular(Eigen::Vector3d(mesh.V.row(v).transpose()) - centre, n);
    const double len = u.norm();
    const double c = len > 0 ? u.dot(r) / len : -2.0;
    if (c > best_cos + 1e-12) {
      best_cos = c;
      best = v;
    }
  }
  return best;
}

int nearest_loop_vertex(const Mesh& mesh, const std::vector<int>& loop,
                        const Eigen::Vector3d& point) {
  int best = -1;
  double bd = std::numeric_limits<double>::infinity();
  for (int v : loop) {
    const double d = (Eigen::Vector3d(mesh.V.row(v).transpose()) - point).squaredNorm();
    if (d < bd) {
      bd = d;
      best = v;
    }
  }
  return best;
}

ReferenceDirection reference_direction(const Skeleton& ss, const Skeleton& ts,
                                       const CutPoint& source_cut, const CutPoint& target_cut,
                                       const std::vector<std::pair<int, int>>& candidates,
                                       const std::vector<int>& excluded, double min_angle_sin) {
  ReferenceDirection out;
  const std::vector<double> dist = distances_from_point(ss, source_cut.branch, source_cut.t);
  double best_d = std::numeric_limits<double>::infinity();
  int best = -1, fallback = -1;
  double fallback_sin = 0.15;
  Eigen::Vector3d bs = Eigen::Vector3d::Zero(), bt = bs, fs = bs, ft = bs;
  for (const auto& [g, h] : candidates) {
    if (std::find(excluded.begin(), excluded.end(), g) != excluded.end()) continue;
    const Eigen::Vector3d ds = ss.nodes[static_cast<size_t>(g)].position - source_cut.point;
    const Eigen::Vector3d dt = ts.nodes[static_cast<size_t>(h)].position - target_cut.point;
    if (ds.norm() <= 0 || dt.norm() <= 0) continue;
    const Eigen::Vector3d ps = perpendicular(ds, source_cut.tangent);
    const Eigen::Vector3d pt = perpendicular(dt, target_cut.tangent);
    const double sin_s = ps.norm() / ds.norm(), sin_t = pt.norm() / dt.norm();
    const double s = std::min(sin_s, sin_t);
    if (s >= min_angle_sin) {
      const double d = dist[static_cast<size_t>(g)];
      if (d < best_d || (d == best_d && g < best)) {
        best_d = d;
        best = g;
        bs = ps.normalized();
        bt = pt.normalized();
      }
    } else if (s > fallback_sin) {
      fallback_sin = s;
      fallback = g;
      fs = ps.normalized();
      ft = pt.normalized();
    }
  }
  if (best >= 0) {
    out.feature = best;
    out.source = bs;
    out.target = bt;
  } else if (fallback >= 0) {
    out.feature = fallback;
    out.source = fs;
    out.target = ft;
  }
  return out;
}

}  // namespace xparam
