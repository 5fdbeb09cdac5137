#include "stages/skeletonize/mesh_bvh.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace xparam {
namespace {

constexpr int kLeafSize = 4;

// Möller–Trumbore: the ray parameter s where o + s d crosses triangle (a, b, c), or -1.
double ray_param(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                 const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d pv = d.cross(e2);
  const double det = e1.dot(pv);
  if (std::abs(det) < 1e-300) return -1;
  const double inv = 1.0 / det;
  const Eigen::Vector3d tv = o - a;
  const double u = tv.dot(pv) * inv;
  if (u < 0.0 || u > 1.0) return -1;
  const Eigen::Vector3d qv = tv.cross(e1);
  const double v = d.dot(qv) * inv;
  if (v < 0.0 || u + v > 1.0) return -1;
  return e2.dot(qv) * inv;
}

// Entry parameter of the ray into the box (infinity if it misses).
double ray_box_entry(const Eigen::Vector3d& o, const Eigen::Vector3d& inv_d,
                     const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    double a = (lo[k] - o[k]) * inv_d[k], b = (hi[k] - o[k]) * inv_d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return t0;
}

// Möller–Trumbore: true if the ray o + s d (s > 0) crosses triangle (a, b, c).
bool ray_hits(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
              const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d pv = d.cross(e2);
  const double det = e1.dot(pv);
  if (std::abs(det) < 1e-300) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d tv = o - a;
  const double u = tv.dot(pv) * inv;
  if (u < 0.0 || u > 1.0) return false;
  const Eigen::Vector3d qv = tv.cross(e1);
  const double v = d.dot(qv) * inv;
  if (v < 0.0 || u + v > 1.0) return false;
  return e2.dot(qv) * inv > 0.0;
}

bool ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& inv_d, const Eigen::Vector3d& lo,
             const Eigen::Vector3d& hi) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    double a = (lo[k] - o[k]) * inv_d[k], b = (hi[k] - o[k]) * inv_d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

double box_sq_dist(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    double d = std::max({lo[k] - p[k], 0.0, p[k] - hi[k]});
    s += d * d;
  }
  return s;
}

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double den = d1 - d3;
    return den != 0 ? Eigen::Vector3d(a + (d1 / den) * ab) : a;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double den = d2 - d6;
    return den != 0 ? Eigen::Vector3d(a + (d2 / den) * ac) : a;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double den = (d4 - d3) + (d5 - d6);
    return den != 0 ? Eigen::Vector3d(b + ((d4 - d3) / den) * (c - b)) : b;
  }
  const double sum = va + vb + vc;
  if (!(std::abs(sum) > 0)) return a;
  const double v = vb / sum, w = vc / sum;
  return a + ab * v + ac * w;
}

}  // namespace

TriangleBvh::TriangleBvh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) : V_(V), F_(F) {
  const int nf = static_cast<int>(F_.rows());
  order_.resize(static_cast<size_t>(nf));
  centroid_.resize(static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f) {
    order_[static_cast<size_t>(f)] = f;
    centroid_[static_cast<size_t>(f)] =
        (V_.row(F_(f, 0)) + V_.row(F_(f, 1)) + V_.row(F_(f, 2))).transpose() / 3.0;
  }
  nodes_.reserve(static_cast<size_t>(2 * nf / kLeafSize + 2));
  if (nf > 0) build(0, nf);
}

int TriangleBvh::build(int begin, int end) {
  Node node;
  node.lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  node.hi = -node.lo;
  for (int i = begin; i < end; ++i) {
    const int f = order_[static_cast<size_t>(i)];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = V_.row(F_(f, k));
      node.lo = node.lo.cwiseMin(p);
      node.hi = node.hi.cwiseMax(p);
    }
  }
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back(node);
  if (end - begin <= kLeafSize) {
    nodes_[static_cast<size_t>(id)].begin = begin;
    nodes_[static_cast<size_t>(id)].end = end;
    return id;
  }
  int axis;
  (node.hi - node.lo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int a, int b) {
                     const double ca = centroid_[static_cast<size_t>(a)][axis];
                     const double cb = centroid_[static_cast<size_t>(b)][axis];
                     return ca < cb || (ca == cb && a < b);
                   });
  const int l = build(begin, mid);
  const int r = build(mid, end);
  nodes_[static_cast<size_t>(id)].left = l;
  nodes_[static_cast<size_t>(id)].right = r;
  return id;
}

int TriangleBvh::count_crossings(const Eigen::Vector3d& p, const Eigen::Vector3d& d) const {
  if (nodes_.empty()) return 0;
  const Eigen::Vector3d inv_d(1.0 / d[0], 1.0 / d[1], 1.0 / d[2]);
  int count = 0;
  std::vector<int> stack{0};
  while (!stack.empty()) {
    const Node& n = nodes_[static_cast<size_t>(stack.back())];
    stack.pop_back();
    if (!ray_box(p, inv_d, n.lo, n.hi)) continue;
    if (n.left < 0) {
      for (int i = n.begin; i < n.end; ++i) {
        const int f = order_[static_cast<size_t>(i)];
        if (ray_hits(p, d, V_.row(F_(f, 0)), V_.row(F_(f, 1)), V_.row(F_(f, 2)))) ++count;
      }
    } else {
      stack.push_back(n.left);
      stack.push_back(n.right);
    }
  }
  return count;
}

bool TriangleBvh::contains(const Eigen::Vector3d& p) const {
  static const Eigen::Vector3d dirs[3] = {Eigen::Vector3d(0.5773, 0.5574, 0.5967).normalized(),
                                          Eigen::Vector3d(-0.6412, 0.3361, -0.6898).normalized(),
                                          Eigen::Vector3d(0.2219, -0.9137, 0.3404).normalized()};
  int votes = 0;
  for (const auto& d : dirs) votes += count_crossings(p, d) % 2;
  return votes >= 2;
}

double TriangleBvh::first_hit(const Eigen::Vector3d& p, const Eigen::Vector3d& d, double s_min,
                              int* face) const {
  double best = std::numeric_limits<double>::infinity();
  int best_f = -1;
  if (!nodes_.empty()) {
    const Eigen::Vector3d inv_d(1.0 / d[0], 1.0 / d[1], 1.0 / d[2]);
    std::vector<int> stack{0};
    while (!stack.empty()) {
      const Node& n = nodes_[static_cast<size_t>(stack.back())];
      stack.pop_back();
      const double entry = ray_box_entry(p, inv_d, n.lo, n.hi);
      if (entry == std::numeric_limits<double>::infinity() || entry > best) continue;
      if (n.left < 0) {
        for (int i = n.begin; i < n.end; ++i) {
          const int f = order_[static_cast<size_t>(i)];
          const double s = ray_param(p, d, V_.row(F_(f, 0)), V_.row(F_(f, 1)), V_.row(F_(f, 2)));
          if (s > s_min && (s < best || (s == best && f < best_f))) {
            best = s;
            best_f = f;
          }
        }
      } else {
        stack.push_back(n.left);
        stack.push_back(n.right);
      }
    }
  }
  if (face) *face = best_f;
  return best;
}

double TriangleBvh::squared_distance(const Eigen::Vector3d& p, Eigen::Vector3d* closest,
                                     int* face) const {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_p = p;
  int best_f = -1;
  if (nodes_.empty()) return best;
  std::vector<int> stack{0};
  while (!stack.empty()) {
    const int id = stack.back();
    stack.pop_back();
    const Node& n = nodes_[static_cast<size_t>(id)];
    if (box_sq_dist(p, n.lo, n.hi) >= best) continue;
    if (n.left < 0) {
      for (int i = n.begin; i < n.end; ++i) {
        const int f = order_[static_cast<size_t>(i)];
        const Eigen::Vector3d q =
            closest_on_triangle(p, V_.row(F_(f, 0)), V_.row(F_(f, 1)), V_.row(F_(f, 2)));
        const double d2 = (q - p).squaredNorm();
        if (d2 < best || (d2 == best && f < best_f)) {
          best = d2;
          best_p = q;
          best_f = f;
        }
      }
    } else {
      // Visit the nearer child first.
      const Node& a = nodes_[static_cast<size_t>(n.left)];
      const Node& b = nodes_[static_cast<size_t>(n.right)];
      if (box_sq_dist(p, a.lo, a.hi) <= box_sq_dist(p, b.lo, b.hi)) {
        stack.push_back(n.right);
        stack.push_back(n.left);
      } else {
        stack.push_back(n.left);
        stack.push_back(n.right);
      }
    }
  }
  if (closest) *closest = best_p;
  if (face) *face = best_f;
  return best;
}

}  // namespace xparam
