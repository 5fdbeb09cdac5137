#include "stages/skelmatch/skeleton_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

#include "common/errors.h"

namespace xparam::skelmatch {
namespace {

// Branch polylines smoothed with fixed ends (features keep their positions).
std::vector<Eigen::Vector3d> smoothed_positions(const Skeleton& s, int iterations) {
  std::vector<Eigen::Vector3d> p(s.nodes.size());
  for (size_t v = 0; v < s.nodes.size(); ++v) p[v] = s.nodes[v].position;
  if (iterations <= 0) return p;
  for (const auto& b : s.branches) {
    if (b.nodes.size() < 3) continue;
    std::vector<Eigen::Vector3d> q(b.nodes.size());
    for (size_t k = 0; k < b.nodes.size(); ++k) q[k] = p[static_cast<size_t>(b.nodes[k])];
    std::vector<Eigen::Vector3d> r = q;
    for (int it = 0; it < iterations; ++it) {
      for (size_t k = 1; k + 1 < q.size(); ++k) r[k] = 0.25 * (q[k - 1] + 2 * q[k] + q[k + 1]);
      std::swap(q, r);
    }
    for (size_t k = 1; k + 1 < q.size(); ++k) p[static_cast<size_t>(b.nodes[k])] = q[k];
  }
  return p;
}

}  // namespace

SkeletonTree::SkeletonTree(const Skeleton& skeleton, int smoothing) : s_(&skeleton) {
  const int n = static_cast<int>(skeleton.nodes.size());
  if (n == 0) throw AlgorithmError("SkeletonTree: skeleton has no nodes");
  smooth_ = smoothed_positions(skeleton, smoothing);
  auto edge_len = [this](const Skeleton&, int a, int b) { return edge_length(a, b); };
  std::vector<std::vector<int>> graph(static_cast<size_t>(n));
  for (const auto& e : skeleton.edges) {
    graph[static_cast<size_t>(e[0])].push_back(e[1]);
    graph[static_cast<size_t>(e[1])].push_back(e[0]);
  }
  for (auto& g : graph) std::sort(g.begin(), g.end());

  // Shortest-path tree from node 0 (the skeleton itself when it is a tree).
  parent_.assign(static_cast<size_t>(n), -1);
  root_dist_.assign(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
  depth_.assign(static_cast<size_t>(n), 0);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  root_dist_[0] = 0;
  q.push({0.0, 0});
  std::vector<char> done(static_cast<size_t>(n), 0);
  std::vector<int> order;  // nodes in order of settling: parents before children
  order.reserve(static_cast<size_t>(n));
  while (!q.empty()) {
    auto [d, u] = q.top();
    q.pop();
    if (done[static_cast<size_t>(u)]) continue;
    done[static_cast<size_t>(u)] = 1;
    order.push_back(u);
    for (int v : graph[static_cast<size_t>(u)]) {
      if (done[static_cast<size_t>(v)]) continue;
      double nd = d + edge_len(skeleton, u, v);
      if (nd < root_dist_[static_cast<size_t>(v)]) {
        root_dist_[static_cast<size_t>(v)] = nd;
        parent_[static_cast<size_t>(v)] = u;
        q.push({nd, v});
      }
    }
  }
  if (static_cast<int>(order.size()) != n)
    throw AlgorithmError("SkeletonTree: skeleton is not connected");
  adj_.assign(static_cast<size_t>(n), {});
  for (int v : order) {
    int p = parent_[static_cast<size_t>(v)];
    if (p < 0) continue;
    depth_[static_cast<size_t>(v)] = depth_[static_cast<size_t>(p)] + 1;
    adj_[static_cast<size_t>(v)].push_back(p);
    adj_[static_cast<size_t>(p)].push_back(v);
  }
  for (auto& a : adj_) std::sort(a.begin(), a.end());

  // Weights.
  w_.assign(static_cast<size_t>(n), 0.0);
  if (!skeleton.vertex_node.empty()) {
    for (int v : skeleton.vertex_node)
      if (v >= 0 && v < n) w_[static_cast<size_t>(v)] += 1.0;
  } else {
    for (int v = 0; v < n; ++v)
      w_[static_cast<size_t>(v)] =
          static_cast<double>(skeleton.nodes[static_cast<size_t>(v)].vertices.size());
  }
  total_w_ = 0;
  for (double x : w_) total_w_ += x;
  if (!(total_w_ > 0)) {
    std::fill(w_.begin(), w_.end(), 1.0);
    total_w_ = n;
  }

  // Vertex-weighted mean distances by re-rooting: S(c) = S(p) + len(p, c) * (W - 2 Wsub(c)).
  std::vector<double> sub(w_);
  for (size_t i = order.size(); i-- > 1;) {
    int v = order[i];
    sub[static_cast<size_t>(parent_[static_cast<size_t>(v)])] += sub[static_cast<size_t>(v)];
  }
  std::vector<double> S(static_cast<size_t>(n), 0.0);
  for (int v = 0; v < n; ++v)
    S[0] += w_[static_cast<size_t>(v)] * root_dist_[static_cast<size_t>(v)];
  for (size_t i = 1; i < order.size(); ++i) {
    int v = order[i];
    int p = parent_[static_cast<size_t>(v)];
    S[static_cast<size_t>(v)] =
        S[static_cast<size_t>(p)] +
        edge_len(skeleton, p, v) * (total_w_ - 2 * sub[static_cast<size_t>(v)]);
  }
  mean_dist_.resize(static_cast<size_t>(n));
  centre_ = 0;
  for (int v = 0; v < n; ++v) {
    mean_dist_[static_cast<size_t>(v)] = S[static_cast<size_t>(v)] / total_w_;
    if (mean_dist_[static_cast<size_t>(v)] < mean_dist_[static_cast<size_t>(centre_)] - 1e-12)
      centre_ = v;
  }

  // D: the (measured) tree diameter, by two sweeps.
  {
    int a = 0;
    for (int v = 0; v < n; ++v)
      if (root_dist_[static_cast<size_t>(v)] > root_dist_[static_cast<size_t>(a)]) a = v;
    double best = 0;
    for (int v = 0; v < n; ++v) best = std::max(best, distance(a, v));
    D_ = best > 0 ? best : (skeleton.D > 0 ? skeleton.D : 1.0);
  }

  std::vector<double> radii;
  for (const auto& nd : skeleton.nodes)
    if (nd.radius > 0 && std::isfinite(nd.radius)) radii.push_back(nd.radius);
  if (!radii.empty()) {
    std::nth_element(radii.begin(), radii.begin() + static_cast<long>(radii.size() / 2),
                     radii.end());
    median_radius_ = radii[radii.size() / 2];
  }

  // Node coordinates and edge -> branch lookup.
  node_point_.assign(static_cast<size_t>(n), SkeletonPoint());
  for (const auto& b : skeleton.branches) {
    for (size_t k = 0; k < b.nodes.size(); ++k) {
      SkeletonPoint& p = node_point_[static_cast<size_t>(b.nodes[k])];
      if (p.branch < 0) {
        p.branch = b.id;
        p.t = b.arc.empty() ? 0.0 : b.arc[k];
        p.point = position(b.nodes[k]);
      }
      if (k + 1 < b.nodes.size()) {
        int a = b.nodes[k], c = b.nodes[k + 1];
        edge_branch_.emplace(std::make_pair(std::min(a, c), std::max(a, c)),
                             std::make_pair(b.id, static_cast<int>(k)));
      }
    }
  }
  for (int v = 0; v < n; ++v)
    if (node_point_[static_cast<size_t>(v)].branch < 0)
      throw AlgorithmError("SkeletonTree: node " + std::to_string(v) + " lies on no branch");
}

int SkeletonTree::lca(int a, int b) const {
  while (depth_[static_cast<size_t>(a)] > depth_[static_cast<size_t>(b)])
    a = parent_[static_cast<size_t>(a)];
  while (depth_[static_cast<size_t>(b)] > depth_[static_cast<size_t>(a)])
    b = parent_[static_cast<size_t>(b)];
  while (a != b) {
    a = parent_[static_cast<size_t>(a)];
    b = parent_[static_cast<size_t>(b)];
  }
  return a;
}

double SkeletonTree::distance(int a, int b) const {
  int c = lca(a, b);
  return root_dist_[static_cast<size_t>(a)] + root_dist_[static_cast<size_t>(b)] -
         2 * root_dist_[static_cast<size_t>(c)];
}

std::vector<int> SkeletonTree::path(int a, int b) const {
  int c = lca(a, b);
  std::vector<int> up, down;
  for (int v = a; v != c; v = parent_[static_cast<size_t>(v)]) up.push_back(v);
  for (int v = b; v != c; v = parent_[static_cast<size_t>(v)]) down.push_back(v);
  up.push_back(c);
  up.insert(up.end(), down.rbegin(), down.rend());
  return up;
}

int SkeletonTree::median(int a, int b, int c) const {
  int x = lca(a, b), y = lca(b, c), z = lca(a, c);
  int best = x;
  if (depth_[static_cast<size_t>(y)] > depth_[static_cast<size_t>(best)]) best = y;
  if (depth_[static_cast<size_t>(z)] > depth_[static_cast<size_t>(best)]) best = z;
  return best;
}

SkeletonPoint SkeletonTree::node_point(int v) const { return node_point_[static_cast<size_t>(v)]; }

double SkeletonTree::edge_length(int a, int b) const {
  return (smooth_[static_cast<size_t>(a)] - smooth_[static_cast<size_t>(b)]).norm();
}

double SkeletonTree::branch_length(int branch) const {
  const SkeletonBranch& b = s_->branches[static_cast<size_t>(branch)];
  double L = 0;
  for (size_t k = 1; k < b.nodes.size(); ++k) L += edge_length(b.nodes[k - 1], b.nodes[k]);
  return L;
}

double SkeletonTree::path_length(const std::vector<int>& path) const {
  double L = 0;
  for (size_t i = 1; i < path.size(); ++i) L += edge_length(path[i - 1], path[i]);
  return L;
}

SkeletonPoint SkeletonTree::point_on_path(const std::vector<int>& path, double fraction) const {
  return point_at_arc(path, std::clamp(fraction, 0.0, 1.0) * path_length(path));
}

SkeletonPoint SkeletonTree::point_at_arc(const std::vector<int>& path, double arc) const {
  if (path.empty()) throw AlgorithmError("SkeletonTree::point_at_arc: empty path");
  if (path.size() == 1 || arc <= 0) return node_point(path.front());
  double acc = 0;
  for (size_t i = 1; i < path.size(); ++i) {
    int a = path[i - 1], c = path[i];
    double len = edge_length(a, c);
    if (acc + len < arc && i + 1 < path.size()) {
      acc += len;
      continue;
    }
    double u = len > 0 ? std::clamp((arc - acc) / len, 0.0, 1.0) : 1.0;
    if (u >= 1.0) return node_point(c);
    auto it = edge_branch_.find({std::min(a, c), std::max(a, c)});
    if (it == edge_branch_.end())
      throw AlgorithmError("SkeletonTree::point_at_arc: edge " + std::to_string(a) + "-" +
                           std::to_string(c) + " lies on no branch");
    const SkeletonBranch& b = s_->branches[static_cast<size_t>(it->second.first)];
    size_t k = static_cast<size_t>(it->second.second);
    double t0 = b.arc[k], t1 = b.arc[k + 1];
    SkeletonPoint p;
    p.branch = b.id;
    p.t = b.nodes[k] == a ? t0 + u * (t1 - t0) : t1 - u * (t1 - t0);
    p.point = (1 - u) * position(a) + u * position(c);
    return p;
  }
  return node_point(path.back());
}

}  // namespace xparam::skelmatch
