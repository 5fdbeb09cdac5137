#include "stages/skelmatch/dense_map.h"

#include <algorithm>
#include <deque>
#include <limits>

#include "common/errors.h"

namespace xparam::skelmatch {
namespace {

/// Marks the nodes of the tree spanned by `marked` nodes (all leaves of it are marked).
std::vector<char> steiner_nodes(const SkeletonTree& tree, const std::vector<char>& marked,
                                int root) {
  const int n = tree.size();
  std::vector<int> parent(static_cast<size_t>(n), -1), order;
  order.reserve(static_cast<size_t>(n));
  std::vector<char> seen(static_cast<size_t>(n), 0);
  std::deque<int> q{root};
  seen[static_cast<size_t>(root)] = 1;
  while (!q.empty()) {
    int u = q.front();
    q.pop_front();
    order.push_back(u);
    for (int v : tree.neighbours(u))
      if (!seen[static_cast<size_t>(v)]) {
        seen[static_cast<size_t>(v)] = 1;
        parent[static_cast<size_t>(v)] = u;
        q.push_back(v);
      }
  }
  std::vector<int> cnt(static_cast<size_t>(n), 0);
  for (size_t i = order.size(); i-- > 0;) {
    int v = order[i];
    cnt[static_cast<size_t>(v)] += marked[static_cast<size_t>(v)];
    if (parent[static_cast<size_t>(v)] >= 0)
      cnt[static_cast<size_t>(parent[static_cast<size_t>(v)])] += cnt[static_cast<size_t>(v)];
  }
  std::vector<char> in(static_cast<size_t>(n), 0);
  for (int v = 0; v < n; ++v) in[static_cast<size_t>(v)] = cnt[static_cast<size_t>(v)] > 0;
  return in;
}

int steiner_degree(const SkeletonTree& tree, const std::vector<char>& in, int v) {
  int d = 0;
  for (int w : tree.neighbours(v)) d += in[static_cast<size_t>(w)];
  return d;
}

/// The nearest marked node reached from `start` without going back through `from`
/// (ties: smallest id). Walks only Steiner nodes.
int nearest_marked(const SkeletonTree& tree, const std::vector<char>& in,
                   const std::vector<char>& marked, int from, int start) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  // Depth-first over the Steiner subtree behind `start`, stopping at marked nodes.
  std::vector<std::pair<int, int>> stack{{start, from}};
  while (!stack.empty()) {
    auto [u, prev] = stack.back();
    stack.pop_back();
    if (marked[static_cast<size_t>(u)]) {
      double d = tree.distance(from, u);
      if (d < best_d - 1e-12 || (d <= best_d + 1e-12 && u < best)) {
        best_d = d;
        best = u;
      }
      continue;
    }
    for (int w : tree.neighbours(u))
      if (w != prev && in[static_cast<size_t>(w)]) stack.push_back({w, u});
  }
  return best;
}

}  // namespace

std::map<int, DerivedImage> derive_branch_images(const SkeletonTree& from, const SkeletonTree& to,
                                                 const std::vector<std::pair<int, int>>& pairs) {
  std::map<int, DerivedImage> out;
  if (pairs.size() < 3) return out;
  const int n = from.size();
  std::vector<char> marked(static_cast<size_t>(n), 0);
  std::vector<int> partner(static_cast<size_t>(n), -1);
  for (const auto& p : pairs) {
    marked[static_cast<size_t>(p.first)] = 1;
    partner[static_cast<size_t>(p.first)] = p.second;
  }
  std::vector<char> in = steiner_nodes(from, marked, pairs.front().first);
  for (int b = 0; b < n; ++b) {
    if (!in[static_cast<size_t>(b)] || marked[static_cast<size_t>(b)]) continue;
    if (steiner_degree(from, in, b) < 3) continue;
    DerivedImage d;
    for (int w : from.neighbours(b))
      if (in[static_cast<size_t>(w)]) d.anchors.push_back(nearest_marked(from, in, marked, b, w));
    std::map<int, int> votes;
    int total = 0;
    for (size_t x = 0; x < d.anchors.size(); ++x)
      for (size_t y = x + 1; y < d.anchors.size(); ++y)
        for (size_t z = y + 1; z < d.anchors.size(); ++z) {
          int m = to.median(partner[static_cast<size_t>(d.anchors[x])],
                            partner[static_cast<size_t>(d.anchors[y])],
                            partner[static_cast<size_t>(d.anchors[z])]);
          ++votes[m];
          ++total;
        }
    int best = -1, best_v = 0;
    for (const auto& [m, v] : votes)
      if (v > best_v) {
        best = m;
        best_v = v;
      }
    d.image = best;
    d.votes = total ? static_cast<double>(best_v) / total : 0.0;
    out[b] = d;
  }
  return out;
}

DenseMap build_dense_map(const SkeletonTree& from, const SkeletonTree& to,
                         const std::vector<std::pair<int, int>>& pairs) {
  const int n = from.size();
  DenseMap map;
  map.image.assign(static_cast<size_t>(n), SkeletonPoint());
  map.attach.assign(static_cast<size_t>(n), -1);
  if (pairs.empty()) {
    // Nothing matched: everything lands on the body centre of the other skeleton.
    for (int v = 0; v < n; ++v) map.image[static_cast<size_t>(v)] = to.node_point(to.centre());
    return map;
  }
  std::vector<int> image_node(static_cast<size_t>(n), -1);
  std::vector<char> marked(static_cast<size_t>(n), 0);
  for (const auto& p : pairs) {
    marked[static_cast<size_t>(p.first)] = 1;
    image_node[static_cast<size_t>(p.first)] = p.second;
  }
  std::vector<char> in = steiner_nodes(from, marked, pairs.front().first);
  // Anchors: the paired nodes and the derived branching points.
  std::vector<char> anchor = marked;
  for (const auto& [b, d] : derive_branch_images(from, to, pairs)) {
    anchor[static_cast<size_t>(b)] = 1;
    image_node[static_cast<size_t>(b)] = d.image;
  }
  for (int v = 0; v < n; ++v)
    if (anchor[static_cast<size_t>(v)]) {
      map.image[static_cast<size_t>(v)] = to.node_point(image_node[static_cast<size_t>(v)]);
      map.attach[static_cast<size_t>(v)] = v;
    }
  // Chains between adjacent anchors: interpolate by arc-length fraction.
  for (int a = 0; a < n; ++a) {
    if (!anchor[static_cast<size_t>(a)]) continue;
    for (int w : from.neighbours(a)) {
      if (!in[static_cast<size_t>(w)]) continue;
      std::vector<int> chain{a};
      int prev = a, cur = w;
      while (!anchor[static_cast<size_t>(cur)]) {
        chain.push_back(cur);
        int next = -1;
        for (int x : from.neighbours(cur))
          if (x != prev && in[static_cast<size_t>(x)]) next = x;
        if (next < 0) throw AlgorithmError("build_dense_map: Steiner chain ends at a non-anchor");
        prev = cur;
        cur = next;
      }
      chain.push_back(cur);
      if (cur < a) continue;  // each chain once
      const std::vector<int> tpath =
          to.path(image_node[static_cast<size_t>(a)], image_node[static_cast<size_t>(cur)]);
      const double L = from.path_length(chain);
      double acc = 0;
      for (size_t k = 1; k + 1 < chain.size(); ++k) {
        acc += from.edge_length(chain[k - 1], chain[k]);
        double s = L > 0 ? acc / L : 0.5;
        map.image[static_cast<size_t>(chain[k])] = to.point_on_path(tpath, s);
        map.attach[static_cast<size_t>(chain[k])] = chain[k];
      }
    }
  }
  // Off the matched paths: the image of the attachment node.
  std::deque<int> q;
  for (int v = 0; v < n; ++v)
    if (in[static_cast<size_t>(v)]) q.push_back(v);
  while (!q.empty()) {
    int u = q.front();
    q.pop_front();
    for (int v : from.neighbours(u))
      if (map.attach[static_cast<size_t>(v)] < 0) {
        map.attach[static_cast<size_t>(v)] = map.attach[static_cast<size_t>(u)];
        map.image[static_cast<size_t>(v)] = map.image[static_cast<size_t>(u)];
        q.push_back(v);
      }
  }
  for (int v = 0; v < n; ++v)
    if (map.attach[static_cast<size_t>(v)] < 0)
      throw AlgorithmError("build_dense_map: node " + std::to_string(v) + " was not mapped");
  return map;
}

}  // namespace xparam::skelmatch
