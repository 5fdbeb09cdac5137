#include "common/locate_in_triangulation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "common/errors.h"

namespace xparam {
namespace {

constexpr double kInsideTolerance = 1e-12;

Eigen::Vector3d clamp_bary(Eigen::Vector3d b) {
  for (int k = 0; k < 3; ++k) b[k] = std::max(0.0, b[k]);
  const double s = b.sum();
  if (s > 0) return b / s;
  return Eigen::Vector3d(1.0 / 3, 1.0 / 3, 1.0 / 3);
}

}  // namespace

TriangleLocator::TriangleLocator(const Eigen::MatrixXd& uv, const Eigen::MatrixXi& F, bool convex,
                                 double cells_per_triangle)
    : uv_(uv.leftCols(2)), F_(F), convex_(convex) {
  const int nf = static_cast<int>(F.rows());
  if (nf == 0) throw AlgorithmError("TriangleLocator: empty triangulation");
  // Adjacency across edges: edge opposite corner k is (F(f,k+1), F(f,k+2)).
  neighbor_ = Eigen::MatrixXi::Constant(nf, 3, -1);
  std::vector<std::array<int, 4>> edges;  // (min, max, face, corner)
  edges.reserve(static_cast<size_t>(3 * nf));
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, (k + 1) % 3), b = F(f, (k + 2) % 3);
      edges.push_back({std::min(a, b), std::max(a, b), f, k});
    }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {
    size_t j = i + 1;
    while (j < edges.size() && edges[j][0] == edges[i][0] && edges[j][1] == edges[i][1]) ++j;
    if (j - i == 2) {
      neighbor_(edges[i][2], edges[i][3]) = edges[i + 1][2];
      neighbor_(edges[i + 1][2], edges[i + 1][3]) = edges[i][2];
    } else {
      for (size_t k = i; k < j; ++k) boundary_edges_.emplace_back(edges[k][2], edges[k][3]);
    }
    i = j;
  }
  std::sort(boundary_edges_.begin(), boundary_edges_.end());
  cells_per_triangle_ = cells_per_triangle;
  max_steps_ = 4 * static_cast<int>(std::sqrt(static_cast<double>(nf))) + 64;
}

void TriangleLocator::update_positions(const Eigen::MatrixXd& uv) {
  if (uv.rows() != uv_.rows()) throw AlgorithmError("TriangleLocator: vertex count changed");
  uv_ = uv.leftCols(2);
  grid_valid_ = false;
}

void TriangleLocator::build_grid() {
  grid_valid_ = true;
  const int nf = static_cast<int>(F_.rows());
  // Uniform grid over the bounding box, each triangle in every cell its bounding box touches.
  lo_ = uv_.colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = uv_.colwise().maxCoeff().transpose();
  Eigen::Vector2d ext = (hi - lo_).cwiseMax(1e-300);
  const double cells = std::max(1.0, cells_per_triangle_ * nf);
  const double aspect = ext.x() / ext.y();
  nx_ = std::clamp(static_cast<int>(std::ceil(std::sqrt(cells * aspect))), 1, 4096);
  ny_ = std::clamp(static_cast<int>(std::ceil(cells / nx_)), 1, 4096);
  cell_size_ = Eigen::Vector2d(ext.x() / nx_, ext.y() / ny_);
  auto cell_range = [&](int f, int* x0, int* x1, int* y0, int* y1) {
    Eigen::Vector2d mn = uv_.row(F_(f, 0)).transpose(), mx = mn;
    for (int k = 1; k < 3; ++k) {
      mn = mn.cwiseMin(uv_.row(F_(f, k)).transpose());
      mx = mx.cwiseMax(uv_.row(F_(f, k)).transpose());
    }
    *x0 = std::clamp(static_cast<int>(std::floor((mn.x() - lo_.x()) / cell_size_.x())), 0, nx_ - 1);
    *x1 = std::clamp(static_cast<int>(std::floor((mx.x() - lo_.x()) / cell_size_.x())), 0, nx_ - 1);
    *y0 = std::clamp(static_cast<int>(std::floor((mn.y() - lo_.y()) / cell_size_.y())), 0, ny_ - 1);
    *y1 = std::clamp(static_cast<int>(std::floor((mx.y() - lo_.y()) / cell_size_.y())), 0, ny_ - 1);
  };
  std::vector<int> count(static_cast<size_t>(nx_) * ny_ + 1, 0);
  for (int f = 0; f < nf; ++f) {
    int x0, x1, y0, y1;
    cell_range(f, &x0, &x1, &y0, &y1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) ++count[static_cast<size_t>(y) * nx_ + x + 1];
  }
  for (size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
  cell_start_ = count;
  cell_faces_.resize(static_cast<size_t>(count.back()));
  std::vector<int> fill(count.begin(), count.end() - 1);
  for (int f = 0; f < nf; ++f) {
    int x0, x1, y0, y1;
    cell_range(f, &x0, &x1, &y0, &y1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        cell_faces_[static_cast<size_t>(fill[static_cast<size_t>(y) * nx_ + x]++)] = f;
  }
}

Eigen::Vector3d TriangleLocator::barycentric(int f, const Eigen::Vector2d& p) const {
  const Eigen::Vector2d a = uv_.row(F_(f, 0)).transpose(), b = uv_.row(F_(f, 1)).transpose(),
                        c = uv_.row(F_(f, 2)).transpose();
  auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return u.x() * v.y() - u.y() * v.x();
  };
  const double area = cross(b - a, c - a);
  if (!(std::abs(area) > 0))
    return Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  return Eigen::Vector3d(cross(b - p, c - p), cross(c - p, a - p), cross(a - p, b - p)) / area;
}

int TriangleLocator::walk(const Eigen::Vector2d& p, int start, PointLocation* out) {
  int f = start, prev = -1;
  for (int step = 0; step < max_steps_; ++step) {
    ++stats_.walk_steps;
    const Eigen::Vector3d b = barycentric(f, p);
    int k;
    const double m = b.minCoeff(&k);
    if (m >= -kInsideTolerance) {
      out->face = f;
      out->bary = clamp_bary(b);
      out->inside = true;
      out->distance = 0;
      return 1;
    }
    if (!(m > -1e300)) return 0;  // degenerate triangle: no usable barycentric coordinates
    int next = neighbor_(f, k);
    if (next == prev) {
      // Do not step straight back: try the other negative side, if any.
      int k2 = -1;
      double m2 = 0;
      for (int q = 0; q < 3; ++q)
        if (q != k && b[q] < m2) {
          m2 = b[q];
          k2 = q;
        }
      if (k2 >= 0) next = neighbor_(f, k2);
    }
    if (next < 0) return -1;  // across a boundary edge
    prev = f;
    f = next;
  }
  return 0;
}

bool TriangleLocator::grid_search(const Eigen::Vector2d& p, PointLocation* out) {
  ++stats_.grid_queries;
  if (!grid_valid_) build_grid();
  int x = static_cast<int>(std::floor((p.x() - lo_.x()) / cell_size_.x()));
  int y = static_cast<int>(std::floor((p.y() - lo_.y()) / cell_size_.y()));
  // A point more than a cell outside the bounding box is in no triangle; one just outside
  // (rounding on the box's edge) is looked up in the nearest cell.
  if (x < -1 || y < -1 || x > nx_ || y > ny_) return false;
  x = std::clamp(x, 0, nx_ - 1);
  y = std::clamp(y, 0, ny_ - 1);
  int best = -1;
  double best_min = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_b;
  const size_t c = static_cast<size_t>(y) * nx_ + x;
  for (int q = cell_start_[c]; q < cell_start_[c + 1]; ++q) {
    const int f = cell_faces_[static_cast<size_t>(q)];
    const Eigen::Vector3d b = barycentric(f, p);
    const double m = b.minCoeff();
    if (m > best_min) {
      best_min = m;
      best = f;
      best_b = b;
    }
  }
  if (best >= 0 && best_min >= -kInsideTolerance) {
    out->face = best;
    out->bary = clamp_bary(best_b);
    out->inside = true;
    out->distance = 0;
    return true;
  }
  return false;
}

PointLocation TriangleLocator::closest_on_boundary(const Eigen::Vector2d& p) const {
  PointLocation best;
  best.inside = false;
  best.distance = std::numeric_limits<double>::infinity();
  for (const auto& [f, k] : boundary_edges_) {
    const int ia = (k + 1) % 3, ib = (k + 2) % 3;
    const Eigen::Vector2d a = uv_.row(F_(f, ia)).transpose(), b = uv_.row(F_(f, ib)).transpose();
    const Eigen::Vector2d d = b - a;
    const double len2 = d.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
    const double dist = (a + t * d - p).norm();
    if (dist < best.distance) {
      best.distance = dist;
      best.face = f;
      best.bary.setZero();
      best.bary[ia] = 1 - t;
      best.bary[ib] = t;
    }
  }
  if (best.face < 0) {  // closed triangulation without boundary: nearest vertex of face 0
    best.face = 0;
    best.bary = Eigen::Vector3d(1, 0, 0);
    best.distance = (uv_.row(F_(0, 0)).transpose() - p).norm();
  }
  return best;
}

PointLocation TriangleLocator::locate(const Eigen::Vector2d& p, int hint) {
  ++stats_.queries;
  PointLocation out;
  if (hint >= 0 && hint < F_.rows()) {
    const int r = walk(p, hint, &out);
    if (r == 1) return out;
    if (r == -1 && convex_) {
      ++stats_.outside;
      return closest_on_boundary(p);
    }
  }
  if (grid_search(p, &out)) return out;
  ++stats_.outside;
  return closest_on_boundary(p);
}

}  // namespace xparam
