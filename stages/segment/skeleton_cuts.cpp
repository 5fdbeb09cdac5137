#include "stages/segment/skeleton_cuts.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <queue>

#include "common/errors.h"

namespace xparam {
namespace {

struct UnionFind {
  std::vector<int> p;
  explicit UnionFind(int n) : p(static_cast<size_t>(n)) { std::iota(p.begin(), p.end(), 0); }
  int find(int x) {
    while (p[static_cast<size_t>(x)] != x) {
      p[static_cast<size_t>(x)] = p[static_cast<size_t>(p[static_cast<size_t>(x)])];
      x = p[static_cast<size_t>(x)];
    }
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) std::swap(a, b);
    p[static_cast<size_t>(a)] = b;  // the smaller root survives
  }
};

// A branch end at a node: (branch, 0 = front / 1 = back).
using BranchEnd = std::pair<int, int>;

int end_node(const Skeleton& s, const BranchEnd& e) {
  const auto& b = s.branches[static_cast<size_t>(e.first)];
  return e.second == 0 ? b.nodes.front() : b.nodes.back();
}

// Walks from `start` along the kept branch end `first`, through nodes of degree 2, until a node
// whose degree is not 2 (or back at `start`). Marks the branches used.
SkeletonPath walk_path(const Skeleton& s, const std::vector<std::vector<BranchEnd>>& ends,
                       const std::vector<char>& kept, const std::vector<int>& degree,
                       std::vector<char>& used, int start, BranchEnd first) {
  SkeletonPath p;
  p.start = start;
  BranchEnd e = first;
  int node = start;
  while (true) {
    const int b = e.first;
    used[static_cast<size_t>(b)] = 1;
    p.branches.push_back(b);
    p.reversed.push_back(static_cast<char>(e.second == 1));
    p.offset.push_back(p.length);
    p.length += s.branches[static_cast<size_t>(b)].length;
    node = end_node(s, {b, 1 - e.second});
    if (node == start || degree[static_cast<size_t>(node)] != 2) break;
    // Continue along the other kept, unused branch at this node.
    bool found = false;
    for (const BranchEnd& x : ends[static_cast<size_t>(node)])
      if (kept[static_cast<size_t>(x.first)] && !used[static_cast<size_t>(x.first)]) {
        e = x;
        found = true;
        break;
      }
    if (!found) break;
  }
  p.end = node;
  return p;
}

void canonicalize(SkeletonPath& p, const Skeleton& s) {
  bool flip = p.start > p.end;
  if (p.start == p.end && p.branches.size() > 1 && p.branches.front() > p.branches.back())
    flip = true;
  if (!flip) return;
  std::swap(p.start, p.end);
  std::reverse(p.branches.begin(), p.branches.end());
  std::reverse(p.reversed.begin(), p.reversed.end());
  for (auto& r : p.reversed) r = static_cast<char>(!r);
  double acc = 0;
  for (size_t i = 0; i < p.branches.size(); ++i) {
    p.offset[i] = acc;
    acc += s.branches[static_cast<size_t>(p.branches[i])].length;
  }
}

std::vector<std::vector<int>> node_adjacency(const Skeleton& s) {
  std::vector<std::vector<int>> adj(s.nodes.size());
  for (const auto& e : s.edges) {
    adj[static_cast<size_t>(e[0])].push_back(e[1]);
    adj[static_cast<size_t>(e[1])].push_back(e[0]);
  }
  for (auto& a : adj) std::sort(a.begin(), a.end());
  return adj;
}

}  // namespace

FilteredSkeleton filter_skeleton(const Skeleton& s, double min_length, double min_share,
                                 const std::function<bool(int)>& force_remove) {
  const int nb = static_cast<int>(s.branches.size());
  const int nn = static_cast<int>(s.nodes.size());
  FilteredSkeleton out;
  out.branch_kept.assign(static_cast<size_t>(nb), 1);
  std::vector<std::vector<BranchEnd>> ends(static_cast<size_t>(nn));
  for (int b = 0; b < nb; ++b) {
    const auto& br = s.branches[static_cast<size_t>(b)];
    if (br.nodes.size() < 2) continue;
    ends[static_cast<size_t>(br.nodes.front())].push_back({b, 0});
    ends[static_cast<size_t>(br.nodes.back())].push_back({b, 1});
  }
  std::vector<int> edeg(static_cast<size_t>(nn), 0);
  for (int v = 0; v < nn; ++v)
    edeg[static_cast<size_t>(v)] = static_cast<int>(ends[static_cast<size_t>(v)].size());
  std::vector<double> branch_vertices(static_cast<size_t>(nb), 0.0);
  for (const auto& c : s.vertex_coord)
    if (c.branch >= 0 && c.branch < nb) branch_vertices[static_cast<size_t>(c.branch)] += 1;
  const double total_vertices = std::max<double>(1.0, static_cast<double>(s.vertex_coord.size()));
  std::vector<double> absorbed(static_cast<size_t>(nn), 0.0);

  struct Candidate {
    int tip;
    std::vector<int> branches;
    std::vector<int> interior;  // nodes passed through (degree 2), excluding tip and far end
    int far;
    double length, weight;
  };
  auto terminal_path = [&](int tip) {
    Candidate c{tip, {}, {}, -1, 0, absorbed[static_cast<size_t>(tip)]};
    int node = tip, from = -1;
    while (true) {
      int b = -1, which = 0;
      for (const BranchEnd& e : ends[static_cast<size_t>(node)])
        if (out.branch_kept[static_cast<size_t>(e.first)] && e.first != from) {
          b = e.first;
          which = e.second;
          break;
        }
      if (b < 0) break;
      c.branches.push_back(b);
      c.length += s.branches[static_cast<size_t>(b)].length;
      c.weight += branch_vertices[static_cast<size_t>(b)];
      from = b;
      node = end_node(s, {b, 1 - which});
      if (node == tip || edeg[static_cast<size_t>(node)] != 2) break;
      c.interior.push_back(node);
      c.weight += absorbed[static_cast<size_t>(node)];
    }
    c.far = node;
    return c;
  };

  while (true) {
    std::vector<int> tips;
    UnionFind uf(nn);
    int kept_branches = 0, kept_nodes = 0;
    for (int v = 0; v < nn; ++v) {
      if (edeg[static_cast<size_t>(v)] == 1) tips.push_back(v);
      if (edeg[static_cast<size_t>(v)] > 0) ++kept_nodes;
    }
    for (int b = 0; b < nb; ++b)
      if (out.branch_kept[static_cast<size_t>(b)] &&
          s.branches[static_cast<size_t>(b)].nodes.size() >= 2) {
        ++kept_branches;
        uf.unite(s.branches[static_cast<size_t>(b)].nodes.front(),
                 s.branches[static_cast<size_t>(b)].nodes.back());
      }
    int components = 0;
    for (int v = 0; v < nn; ++v)
      if (edeg[static_cast<size_t>(v)] > 0 && uf.find(v) == v) ++components;
    const int cycles = kept_branches - kept_nodes + components;
    if (tips.size() <= 2 && cycles == 0) break;
    bool have = false;
    Candidate best;
    bool best_forced = false;
    for (int tip : tips) {
      Candidate c = terminal_path(tip);
      if (c.far == tip || edeg[static_cast<size_t>(c.far)] < 3) continue;  // not hanging
      const bool forced = force_remove && force_remove(tip);
      const bool small = c.length < min_length * s.D || c.weight < min_share * total_vertices;
      if (!forced && !small) continue;
      const bool better =
          !have || (forced && !best_forced) ||
          (forced == best_forced &&
           (c.length < best.length || (c.length == best.length && c.tip < best.tip)));
      if (better) {
        best = c;
        best_forced = forced;
        have = true;
      }
    }
    if (!have) break;
    for (int b : best.branches) out.branch_kept[static_cast<size_t>(b)] = 0;
    edeg[static_cast<size_t>(best.tip)] -= 1;
    for (int v : best.interior) edeg[static_cast<size_t>(v)] -= 2;
    edeg[static_cast<size_t>(best.far)] -= 1;
    absorbed[static_cast<size_t>(best.far)] += best.weight;
    out.removed_tips.push_back(best.tip);
  }

  // Degrees for every node: branch ends as counted, interior nodes of kept branches 2.
  out.degree = edeg;
  for (int b = 0; b < nb; ++b) {
    if (!out.branch_kept[static_cast<size_t>(b)]) continue;
    const auto& nodes = s.branches[static_cast<size_t>(b)].nodes;
    for (size_t i = 1; i + 1 < nodes.size(); ++i) out.degree[static_cast<size_t>(nodes[i])] = 2;
  }
  // Main paths between nodes of degree != 2.
  std::vector<char> used(static_cast<size_t>(nb), 0);
  for (int v = 0; v < nn; ++v) {
    if (edeg[static_cast<size_t>(v)] == 0 || edeg[static_cast<size_t>(v)] == 2) continue;
    for (const BranchEnd& e : ends[static_cast<size_t>(v)]) {
      if (!out.branch_kept[static_cast<size_t>(e.first)] || used[static_cast<size_t>(e.first)])
        continue;
      out.paths.push_back(walk_path(s, ends, out.branch_kept, edeg, used, v, e));
    }
  }
  // Cycles made only of degree-2 nodes: start at their smallest node.
  for (int v = 0; v < nn; ++v) {
    if (edeg[static_cast<size_t>(v)] != 2) continue;
    for (const BranchEnd& e : ends[static_cast<size_t>(v)]) {
      if (!out.branch_kept[static_cast<size_t>(e.first)] || used[static_cast<size_t>(e.first)])
        continue;
      out.paths.push_back(walk_path(s, ends, out.branch_kept, edeg, used, v, e));
    }
  }
  for (auto& p : out.paths) {
    canonicalize(p, s);
    p.terminal = edeg[static_cast<size_t>(p.start)] == 1 || edeg[static_cast<size_t>(p.end)] == 1;
  }
  std::sort(out.paths.begin(), out.paths.end(), [](const SkeletonPath& a, const SkeletonPath& b) {
    if (a.start != b.start) return a.start < b.start;
    if (a.end != b.end) return a.end < b.end;
    return a.branches < b.branches;
  });
  return out;
}

CutPoint cut_at(const Skeleton& s, int branch, double t) {
  CutPoint c;
  const SkeletonBranch& b = s.branches.at(static_cast<size_t>(branch));
  c.branch = branch;
  c.t = std::clamp(t, 0.0, b.length);
  c.point = s.point_at(branch, c.t);
  if (b.nodes.size() >= 2 && b.length > 0) {
    const double h = 0.05 * b.length;
    Eigen::Vector3d d = s.point_at(branch, std::min(b.length, c.t + h)) -
                        s.point_at(branch, std::max(0.0, c.t - h));
    if (d.norm() <= 1e-12 * std::max(1.0, b.length))
      d = s.nodes[static_cast<size_t>(b.nodes.back())].position -
          s.nodes[static_cast<size_t>(b.nodes.front())].position;
    if (d.norm() > 0) c.tangent = d.normalized();
    size_t best = 0;
    for (size_t i = 1; i < b.arc.size(); ++i)
      if (std::abs(b.arc[i] - c.t) < std::abs(b.arc[best] - c.t)) best = i;
    c.node = b.nodes[best];
  } else {
    c.node = b.nodes.front();
  }
  return c;
}

CutPoint cut_on_path(const Skeleton& s, const SkeletonPath& path, double arc) {
  arc = std::clamp(arc, 0.0, path.length);
  size_t i = 0;
  while (i + 1 < path.branches.size() && path.offset[i + 1] <= arc) ++i;
  const int b = path.branches[i];
  const double len = s.branches[static_cast<size_t>(b)].length;
  const double local = std::clamp(arc - path.offset[i], 0.0, len);
  return cut_at(s, b, path.reversed[i] ? len - local : local);
}

double move_cut_off_hubs(const Skeleton& s, const SkeletonPath& p, const std::vector<int>& degree,
                         double arc, bool inner_at_start, double clearance) {
  if (clearance <= 0 || p.branches.size() < 2) return arc;
  std::vector<std::pair<double, double>> windows;  // [lo, hi] in arc length from p.start
  for (size_t i = 1; i < p.branches.size(); ++i) {
    const SkeletonBranch& b = s.branches[static_cast<size_t>(p.branches[i])];
    const int node = p.reversed[i] ? b.nodes.back() : b.nodes.front();
    if (degree[static_cast<size_t>(node)] < 3) continue;
    const double m = clearance * s.nodes[static_cast<size_t>(node)].radius;
    windows.push_back({p.offset[i] - m, p.offset[i] + m});
  }
  // Nor may the cut come near the path's own ends (their junctions are hubs too).
  const double lo = std::max(0.1 * p.length,
                             clearance * s.nodes[static_cast<size_t>(p.start)].radius),
               hi = std::min(0.9 * p.length,
                             p.length - clearance * s.nodes[static_cast<size_t>(p.end)].radius);
  // Overlapping windows act as one; the cut leaves the one it lies in by its inner edge, else
  // by its outer edge.
  std::sort(windows.begin(), windows.end());
  std::vector<std::pair<double, double>> merged;
  for (const auto& w : windows)
    if (!merged.empty() && w.first < merged.back().second)
      merged.back().second = std::max(merged.back().second, w.second);
    else
      merged.push_back(w);
  for (const auto& w : merged) {
    if (!(arc > w.first && arc < w.second)) continue;
    for (double a : {inner_at_start ? w.first : w.second, inner_at_start ? w.second : w.first})
      if (a >= lo && a <= hi) return a;
    return arc;
  }
  return arc;
}

CutPoint transfer_cut(const Skeleton& source, const Skeleton& target, const SkeletonMatch& match,
                      const CutPoint& cut) {
  const SkeletonBranch& b = source.branches.at(static_cast<size_t>(cut.branch));
  int n0 = b.nodes.front(), n1 = b.nodes.front();
  double u = 0;
  if (b.nodes.size() >= 2) {
    size_t i =
        static_cast<size_t>(std::upper_bound(b.arc.begin(), b.arc.end(), cut.t) - b.arc.begin());
    i = std::clamp<size_t>(i, 1, b.arc.size() - 1);
    n0 = b.nodes[i - 1];
    n1 = b.nodes[i];
    const double seg = b.arc[i] - b.arc[i - 1];
    u = seg > 0 ? std::clamp((cut.t - b.arc[i - 1]) / seg, 0.0, 1.0) : 0.0;
  }
  const SkeletonPoint& a = match.source_to_target.at(static_cast<size_t>(n0));
  const SkeletonPoint& c = match.source_to_target.at(static_cast<size_t>(n1));
  if (a.branch == c.branch) return cut_at(target, a.branch, (1 - u) * a.t + u * c.t);
  const SkeletonPoint& near = u < 0.5 ? a : c;
  return cut_at(target, near.branch, near.t);
}

int SkeletonPieces::piece(int branch, double t) const {
  const auto& cuts = branch_cuts[static_cast<size_t>(branch)];
  int k = 0;
  while (k < static_cast<int>(cuts.size()) && cuts[static_cast<size_t>(k)].first < t) ++k;
  return segment_piece[static_cast<size_t>(segment_base[static_cast<size_t>(branch)] + k)];
}

SkeletonPieces split_skeleton(const Skeleton& s, const std::vector<CutPoint>& cuts) {
  SkeletonPieces p;
  const int nb = static_cast<int>(s.branches.size());
  const int nn = static_cast<int>(s.nodes.size());
  p.branch_cuts.assign(static_cast<size_t>(nb), {});
  for (size_t c = 0; c < cuts.size(); ++c)
    p.branch_cuts[static_cast<size_t>(cuts[c].branch)].push_back({cuts[c].t, static_cast<int>(c)});
  int segments = 0;
  p.segment_base.resize(static_cast<size_t>(nb));
  for (int b = 0; b < nb; ++b) {
    auto& bc = p.branch_cuts[static_cast<size_t>(b)];
    std::sort(bc.begin(), bc.end());
    p.segment_base[static_cast<size_t>(b)] = segments;
    segments += static_cast<int>(bc.size()) + 1;
  }
  // Elements: nodes 0..nn-1, then segments.
  UnionFind uf(nn + segments);
  std::vector<int> node_segment(static_cast<size_t>(nn), -1);  // interior nodes
  for (int b = 0; b < nb; ++b) {
    const SkeletonBranch& br = s.branches[static_cast<size_t>(b)];
    const auto& bc = p.branch_cuts[static_cast<size_t>(b)];
    const int base = p.segment_base[static_cast<size_t>(b)];
    uf.unite(br.nodes.front(), nn + base);
    uf.unite(br.nodes.back(), nn + base + static_cast<int>(bc.size()));
    for (size_t i = 1; i + 1 < br.nodes.size(); ++i) {
      int k = 0;
      while (k < static_cast<int>(bc.size()) && bc[static_cast<size_t>(k)].first < br.arc[i]) ++k;
      uf.unite(br.nodes[i], nn + base + k);
    }
  }
  // Number pieces: by smallest node, then node-less pieces by segment.
  std::vector<int> root_piece(static_cast<size_t>(nn + segments), -1);
  p.node_piece.assign(static_cast<size_t>(nn), -1);
  for (int v = 0; v < nn; ++v) {
    const int r = uf.find(v);
    if (root_piece[static_cast<size_t>(r)] < 0) root_piece[static_cast<size_t>(r)] = p.count++;
    p.node_piece[static_cast<size_t>(v)] = root_piece[static_cast<size_t>(r)];
  }
  p.segment_piece.assign(static_cast<size_t>(segments), -1);
  for (int g = 0; g < segments; ++g) {
    const int r = uf.find(nn + g);
    if (root_piece[static_cast<size_t>(r)] < 0) root_piece[static_cast<size_t>(r)] = p.count++;
    p.segment_piece[static_cast<size_t>(g)] = root_piece[static_cast<size_t>(r)];
  }
  p.cut_sides.assign(cuts.size(), {-1, -1});
  for (int b = 0; b < nb; ++b) {
    const auto& bc = p.branch_cuts[static_cast<size_t>(b)];
    const int base = p.segment_base[static_cast<size_t>(b)];
    for (size_t i = 0; i < bc.size(); ++i)
      p.cut_sides[static_cast<size_t>(bc[i].second)] = {
          p.segment_piece[static_cast<size_t>(base + static_cast<int>(i))],
          p.segment_piece[static_cast<size_t>(base + static_cast<int>(i) + 1)]};
  }
  return p;
}

std::vector<double> distances_from_point(const Skeleton& s, int branch, double t) {
  const auto adj = node_adjacency(s);
  std::vector<double> d(s.nodes.size(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  const SkeletonBranch& b = s.branches.at(static_cast<size_t>(branch));
  if (b.nodes.size() < 2) {
    d[static_cast<size_t>(b.nodes.front())] = 0;
    q.push({0, b.nodes.front()});
  } else {
    size_t i = static_cast<size_t>(std::upper_bound(b.arc.begin(), b.arc.end(), t) - b.arc.begin());
    i = std::clamp<size_t>(i, 1, b.arc.size() - 1);
    for (size_t k : {i - 1, i}) {
      const int n = b.nodes[k];
      const double dn = std::abs(b.arc[k] - t);
      if (dn < d[static_cast<size_t>(n)]) {
        d[static_cast<size_t>(n)] = dn;
        q.push({dn, n});
      }
    }
  }
  while (!q.empty()) {
    auto [du, u] = q.top();
    q.pop();
    if (du > d[static_cast<size_t>(u)]) continue;
    for (int v : adj[static_cast<size_t>(u)]) {
      const double nd =
          du + (s.nodes[static_cast<size_t>(u)].position - s.nodes[static_cast<size_t>(v)].position)
                   .norm();
      if (nd < d[static_cast<size_t>(v)]) {
        d[static_cast<size_t>(v)] = nd;
        q.push({nd, v});
      }
    }
  }
  return d;
}

}  // namespace xparam
