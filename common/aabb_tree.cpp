#include "common/aabb_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "common/barycentric.h"
#include "common/errors.h"

namespace xparam {
namespace {

constexpr int kLeafSize = 4;
constexpr int kMaxStack = 128;

double box_sq_distance(const Eigen::Vector3d& q, const Eigen::Vector3d& lo,
                       const Eigen::Vector3d& hi) {
  double d = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double e = q[k] < lo[k] ? lo[k] - q[k] : (q[k] > hi[k] ? q[k] - hi[k] : 0.0);
    d += e * e;
  }
  return d;
}

}  // namespace

void AabbTree::build(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  nodes_.clear();
  faces_.clear();
  corners_.clear();
  unit_normals_.clear();
  slot_of_face_.clear();
  max_depth_ = 0;
  const int nf = static_cast<int>(F.rows());
  if (nf == 0) return;
  if (F.cols() != 3 || V.cols() != 3)
    throw AlgorithmError("AabbTree::build: expected #F by 3 and #V by 3");
  // The splits partition (centroid, face) records stored together, so nth_element compares
  // contiguous memory instead of chasing face ids into a centroid array.
  std::vector<Item> items(static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= V.rows())
        throw AlgorithmError("AabbTree::build: face " + std::to_string(f) +
                             " has a vertex index out of range");
    items[static_cast<size_t>(f)] = {
        (V.row(F(f, 0)) + V.row(F(f, 1)) + V.row(F(f, 2))).transpose() / 3.0, f};
  }
  // Temporary corner storage indexed by face id, used while building boxes.
  corners_.resize(static_cast<size_t>(3 * nf));
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      corners_[static_cast<size_t>(3 * f + k)] = V.row(F(f, k)).transpose();
  nodes_.reserve(static_cast<size_t>(2 * (nf / kLeafSize + 1)));
  build_node(0, nf, items, 1);
  faces_.resize(static_cast<size_t>(nf));
  for (int s = 0; s < nf; ++s) faces_[static_cast<size_t>(s)] = items[static_cast<size_t>(s)].face;
  // Re-store the corners in leaf order for cache-friendly queries.
  std::vector<Eigen::Vector3d> ordered(corners_.size());
  slot_of_face_.assign(static_cast<size_t>(nf), -1);
  for (int s = 0; s < nf; ++s) {
    const int f = faces_[static_cast<size_t>(s)];
    slot_of_face_[static_cast<size_t>(f)] = s;
    for (int k = 0; k < 3; ++k)
      ordered[static_cast<size_t>(3 * s + k)] = corners_[static_cast<size_t>(3 * f + k)];
  }
  corners_.swap(ordered);
  // Unit normals in leaf order: the distance to a face's plane bounds the distance to the face.
  unit_normals_.assign(static_cast<size_t>(nf), Eigen::Vector3d::Zero());
  for (int s = 0; s < nf; ++s) {
    const Eigen::Vector3d n =
        (corners_[static_cast<size_t>(3 * s + 1)] - corners_[static_cast<size_t>(3 * s)])
            .cross(corners_[static_cast<size_t>(3 * s + 2)] - corners_[static_cast<size_t>(3 * s)]);
    const double len = n.norm();
    if (len > 0 && std::isfinite(len)) unit_normals_[static_cast<size_t>(s)] = n / len;
  }
}

int AabbTree::build_node(int begin, int end, std::vector<Item>& items, int depth) {
  max_depth_ = std::max(max_depth_, depth);
  const int id = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  Eigen::Vector3d clo = lo, chi = hi;
  for (int s = begin; s < end; ++s) {
    const Item& it = items[static_cast<size_t>(s)];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& c = corners_[static_cast<size_t>(3 * it.face + k)];
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
    }
    clo = clo.cwiseMin(it.centroid);
    chi = chi.cwiseMax(it.centroid);
  }
  nodes_[static_cast<size_t>(id)].lo = lo;
  nodes_[static_cast<size_t>(id)].hi = hi;
  if (end - begin <= kLeafSize || depth >= kMaxStack / 2 - 2) {
    nodes_[static_cast<size_t>(id)].begin = begin;
    nodes_[static_cast<size_t>(id)].end = end;
    return id;
  }
  int axis = 0;
  const Eigen::Vector3d ext = chi - clo;
  if (ext[1] > ext[axis]) axis = 1;
  if (ext[2] > ext[axis]) axis = 2;
  const int mid = begin + (end - begin) / 2;
  // A total order (ties by face id): the split, and so the tree, is unique.
  std::nth_element(items.begin() + begin, items.begin() + mid, items.begin() + end,
                   [axis](const Item& a, const Item& b) {
                     const double ca = a.centroid[axis], cb = b.centroid[axis];
                     return ca < cb || (ca == cb && a.face < b.face);
                   });
  nodes_[static_cast<size_t>(id)].begin = nodes_[static_cast<size_t>(id)].end = 0;
  build_node(begin, mid, items, depth + 1);
  const int right = build_node(mid, end, items, depth + 1);
  nodes_[static_cast<size_t>(id)].right = right;
  return id;
}

ClosestPoint AabbTree::face_distance(const Eigen::Vector3d& q, int f) const {
  ClosestPoint r;
  const size_t s = static_cast<size_t>(slot_of_face_.at(static_cast<size_t>(f)));
  r.face = f;
  r.point = closest_point_on_triangle(q, corners_[3 * s], corners_[3 * s + 1], corners_[3 * s + 2],
                                      &r.bary);
  r.sq_distance = (q - r.point).squaredNorm();
  return r;
}

void AabbTree::search(const Eigen::Vector3d& q, ClosestPoint& best) const {
  // Nodes to visit with their box distance (computed once, when the parent is expanded).
  int stack[kMaxStack];
  double stack_distance[kMaxStack];
  int top = 0;
  stack[top] = 0;
  stack_distance[top++] = box_sq_distance(q, nodes_[0].lo, nodes_[0].hi);
  while (top > 0) {
    --top;
    if (stack_distance[top] > best.sq_distance) continue;
    const Node& node = nodes_[static_cast<size_t>(stack[top])];
    if (node.right < 0) {
      for (int s = node.begin; s < node.end; ++s) {
        const size_t k = static_cast<size_t>(s);
        // The face is no nearer than its plane (a zero normal gives the bound 0).
        const double h = unit_normals_[k].dot(q - corners_[3 * k]);
        if (h * h > best.sq_distance) continue;
        Eigen::Vector3d bary;
        const Eigen::Vector3d p = closest_point_on_triangle(q, corners_[3 * k], corners_[3 * k + 1],
                                                            corners_[3 * k + 2], &bary);
        const double d = (q - p).squaredNorm();
        const int f = faces_[k];
        if (d < best.sq_distance || (d == best.sq_distance && f < best.face)) {
          best.sq_distance = d;
          best.face = f;
          best.point = p;
          best.bary = bary;
        }
      }
      continue;
    }
    const int left = static_cast<int>(&node - nodes_.data()) + 1;
    const int right = node.right;
    const Node& l = nodes_[static_cast<size_t>(left)];
    const Node& r = nodes_[static_cast<size_t>(right)];
    const double dl = box_sq_distance(q, l.lo, l.hi);
    const double dr = box_sq_distance(q, r.lo, r.hi);
    auto push = [&](int id, double d) {
      stack[top] = id;
      stack_distance[top++] = d;
    };
    // Push the farther child first so the nearer one is searched first.
    if (dl <= dr) {
      if (dr <= best.sq_distance) push(right, dr);
      if (dl <= best.sq_distance) push(left, dl);
    } else {
      if (dl <= best.sq_distance) push(left, dl);
      if (dr <= best.sq_distance) push(right, dr);
    }
  }
}

ClosestPoint AabbTree::closest_point(const Eigen::Vector3d& q) const {
  ClosestPoint best;
  if (faces_.empty()) return best;
  best.sq_distance = std::numeric_limits<double>::infinity();
  best.face = std::numeric_limits<int>::max();
  search(q, best);
  return best;
}

ClosestPoint AabbTree::closest_point(const Eigen::Vector3d& q, int hint_face) const {
  if (faces_.empty()) return ClosestPoint();
  if (hint_face < 0 || hint_face >= num_faces()) return closest_point(q);
  ClosestPoint best = face_distance(q, hint_face);
  search(q, best);
  return best;
}

std::vector<ClosestPoint> AabbTree::closest_points(const Eigen::MatrixXd& Q, int threads) const {
  const int n = static_cast<int>(Q.rows());
  std::vector<ClosestPoint> out(static_cast<size_t>(n));
  int nt = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  nt = std::max(1, std::min(nt, n / 256 + 1));
  const int block = (n + nt - 1) / nt;
  auto work = [&](int t) {
    int hint = -1;
    for (int i = t * block; i < std::min(n, (t + 1) * block); ++i) {
      out[static_cast<size_t>(i)] = closest_point(Q.row(i).transpose(), hint);
      hint = out[static_cast<size_t>(i)].face;
    }
  };
  if (nt == 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < nt; ++t) pool.emplace_back(work, t);
    for (auto& th : pool) th.join();
  }
  return out;
}

}  // namespace xparam
