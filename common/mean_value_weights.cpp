#include "common/mean_value_weights.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/errors.h"

namespace xparam {
namespace {

Eigen::Vector3d row3(const Eigen::MatrixXd& V, int i) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int k = 0; k < std::min<int>(3, static_cast<int>(V.cols())); ++k) p[k] = V(i, k);
  return p;
}

// tan(theta/2) of the angle between a and b, capped.
double half_angle_tangent(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double la,
                          double lb) {
  const double s = a.cross(b).norm();
  const double c = la * lb + a.dot(b);
  constexpr double kCap = 1e8;
  if (c <= s / kCap) return kCap;
  return s / c;
}

}  // namespace

int EdgeWeights::find(int i, int j) const {
  auto b = neighbor.begin() + offset[static_cast<size_t>(i)];
  auto e = neighbor.begin() + offset[static_cast<size_t>(i) + 1];
  auto it = std::lower_bound(b, e, j);
  if (it == e || *it != j) return -1;
  return static_cast<int>(it - neighbor.begin());
}

EdgeWeights mesh_adjacency(const Eigen::MatrixXi& F, int n) {
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a < 0 || a >= n || b < 0 || b >= n)
        throw AlgorithmError("mesh_adjacency: face " + std::to_string(f) +
                             " has a vertex index out of range");
    }
  // Every face side a-b lists b at a and a at b: counted, placed in one flat array (a vertex's
  // entries contiguous), then sorted and made unique per vertex. (Flat instead of a vector per
  // vertex: 55 -> 27 ms of a one-thread reproject profile on the 19k horse.)
  std::vector<int> start(static_cast<size_t>(n) + 1, 0);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      ++start[static_cast<size_t>(F(f, k)) + 1];
      ++start[static_cast<size_t>(F(f, (k + 1) % 3)) + 1];
    }
  for (int i = 0; i < n; ++i) start[static_cast<size_t>(i) + 1] += start[static_cast<size_t>(i)];
  std::vector<int> all(static_cast<size_t>(start.back()));
  std::vector<int> next(start.begin(), start.end() - 1);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      all[static_cast<size_t>(next[static_cast<size_t>(a)]++)] = b;
      all[static_cast<size_t>(next[static_cast<size_t>(b)]++)] = a;
    }
  EdgeWeights w;
  w.offset.assign(static_cast<size_t>(n) + 1, 0);
  w.neighbor.reserve(all.size() / 2 + 1);
  for (int i = 0; i < n; ++i) {
    const auto b = all.begin() + start[static_cast<size_t>(i)];
    const auto e = all.begin() + start[static_cast<size_t>(i) + 1];
    std::sort(b, e);
    w.neighbor.insert(w.neighbor.end(), b, std::unique(b, e));
    w.offset[static_cast<size_t>(i) + 1] = static_cast<int>(w.neighbor.size());
  }
  w.weight.assign(w.neighbor.size(), 0.0);
  w.reverse.assign(w.neighbor.size(), -1);
  for (int i = 0; i < n; ++i)
    for (int e = w.offset[static_cast<size_t>(i)]; e < w.offset[static_cast<size_t>(i) + 1]; ++e)
      w.reverse[static_cast<size_t>(e)] = w.find(w.neighbor[static_cast<size_t>(e)], i);
  return w;
}

EdgeWeights mean_value_weights(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                               MeanValueReport* report, double floor_ratio) {
  const int n = static_cast<int>(V.rows());
  EdgeWeights w = mesh_adjacency(F, n);
  MeanValueReport rep;
  for (int f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int i = F(f, k), j = F(f, (k + 1) % 3), l = F(f, (k + 2) % 3);
      const Eigen::Vector3d pi = row3(V, i);
      const Eigen::Vector3d a = row3(V, j) - pi, b = row3(V, l) - pi;
      const double la = a.norm(), lb = b.norm();
      if (!(la > 0) || !(lb > 0) || !std::isfinite(la) || !std::isfinite(lb)) {
        ++rep.skipped_corners;
        continue;
      }
      const double t = half_angle_tangent(a, b, la, lb);
      w.weight[static_cast<size_t>(w.find(i, j))] += t / la;
      w.weight[static_cast<size_t>(w.find(i, l))] += t / lb;
    }
  }
  for (int i = 0; i < n; ++i) {
    const int b = w.offset[static_cast<size_t>(i)], e = w.offset[static_cast<size_t>(i) + 1];
    double wmax = 0;
    for (int k = b; k < e; ++k)
      if (std::isfinite(w.weight[static_cast<size_t>(k)]))
        wmax = std::max(wmax, w.weight[static_cast<size_t>(k)]);
    const double floor = wmax > 0 ? wmax * floor_ratio : 1.0;
    for (int k = b; k < e; ++k) {
      double& x = w.weight[static_cast<size_t>(k)];
      if (!std::isfinite(x) || !(x >= floor)) {
        x = floor;
        ++rep.floored_weights;
      }
    }
  }
  if (report) *report = rep;
  return w;
}

void normalize_rows(EdgeWeights& w) {
  for (int i = 0; i < w.num_vertices(); ++i) {
    const int b = w.offset[static_cast<size_t>(i)], e = w.offset[static_cast<size_t>(i) + 1];
    double s = 0;
    for (int k = b; k < e; ++k) s += w.weight[static_cast<size_t>(k)];
    if (b == e) continue;
    if (!(s > 0) || !std::isfinite(s))
      throw AlgorithmError("normalize_rows: row " + std::to_string(i) +
                           " has a non-positive or non-finite weight sum");
    for (int k = b; k < e; ++k) w.weight[static_cast<size_t>(k)] /= s;
  }
}

}  // namespace xparam
