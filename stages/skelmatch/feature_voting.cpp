#include "stages/skelmatch/feature_voting.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>

#include "common/errors.h"
#include "common/log.h"

namespace xparam::skelmatch {
namespace {

/// Intrinsic descriptors of one terminal node (all scale-free).
struct TerminalInfo {
  int node = -1;
  double ecc = 0;         ///< vertex-weighted mean tree distance to all nodes / D
  double dcore = 0;       ///< tree distance to the body centre / D
  double len = 0;         ///< own terminal branch length / D
  double share = 0;       ///< vertex share of the own terminal branch (without its far end)
  double limb_len = 0;    ///< limb length / D (see limb_root)
  double limb_share = 0;  ///< vertex share of the limb (the part cut off at its root)
  double logr = 0;        ///< log(mean limb radius / median radius)
  bool has_radius = false;
  double own_logr = 0;  ///< log(mean own branch radius / median radius)
  bool has_own_radius = false;
  int limb_root = -1;
  int limb_first = -1;  ///< the limb's node next to limb_root (-1 when the limb is empty)
  double unmatched_cost = 0;
};

/// Largest tree distance from `v` into the part of the tree behind its neighbour `w`.
double subtree_extent(const SkeletonTree& tree, int v, int w) {
  double best = 0;
  std::vector<std::pair<int, int>> stack{{w, v}};
  std::vector<double> dist{tree.edge_length(v, w)};
  while (!stack.empty()) {
    auto [u, prev] = stack.back();
    double d = dist.back();
    stack.pop_back();
    dist.pop_back();
    best = std::max(best, d);
    for (int x : tree.neighbours(u))
      if (x != prev) {
        stack.push_back({x, u});
        dist.push_back(d + tree.edge_length(u, x));
      }
  }
  return best;
}

/// Vertex weight of the part of the tree containing `start` once `cut` is removed.
double part_weight(const SkeletonTree& tree, int start, int cut) {
  double w = 0;
  std::vector<std::pair<int, int>> stack{{start, cut}};
  while (!stack.empty()) {
    auto [u, prev] = stack.back();
    stack.pop_back();
    w += tree.weights()[static_cast<size_t>(u)];
    for (int x : tree.neighbours(u))
      if (x != prev && x != cut) stack.push_back({x, u});
  }
  return w;
}

TerminalInfo describe_terminal(const SkeletonTree& tree, int node, const SkelmatchOptions& o) {
  const Skeleton& s = tree.skeleton();
  TerminalInfo t;
  t.node = node;
  const double D = tree.D();
  t.ecc = tree.mean_distance(node) / D;
  t.dcore = tree.distance(node, tree.centre()) / D;
  const SkeletonBranch* br = nullptr;
  for (const auto& b : s.branches)
    if (b.nodes.front() == node || b.nodes.back() == node) {
      br = &b;
      break;
    }
  if (br) {
    t.len = tree.branch_length(br->id) / D;
    size_t lo = br->nodes.front() == node ? 0 : 1;
    size_t hi = br->nodes.front() == node ? br->nodes.size() - 1 : br->nodes.size();
    if (br->nodes.size() == 1) hi = 1;
    double w = 0, r = 0;
    for (size_t k = lo; k < hi; ++k) {
      w += tree.weights()[static_cast<size_t>(br->nodes[k])];
      r += s.nodes[static_cast<size_t>(br->nodes[k])].radius;
    }
    t.share = w / tree.total_weight();
    if (hi > lo && tree.median_radius() > 0 && r > 0) {
      t.own_logr = std::log((r / static_cast<double>(hi - lo)) / tree.median_radius());
      t.has_own_radius = std::isfinite(t.own_logr);
    }
  }
  // The limb: walk towards the body centre through junctions whose side subtrees are all
  // spurs (toes, fingers, ears: short and light, see SkelmatchOptions::spur_extent); it ends
  // at the first junction with a substantial side subtree.
  const std::vector<int> P = tree.path(node, tree.centre());
  int root = P.back();
  double walked = 0;
  for (size_t k = 1; k < P.size(); ++k) {
    walked += tree.edge_length(P[k - 1], P[k]);
    const int v = P[k];
    if (k + 1 == P.size()) break;
    if (tree.neighbours(v).size() <= 2) continue;
    bool small = true;
    for (int w : tree.neighbours(v)) {
      if (w == P[k - 1] || w == P[k + 1]) continue;
      // A spur is short (absolutely or next to the part walked so far) and light (absolutely or
      // next to the part walked so far): a finger next to an arm is; a head next to an arm is
      // not, however short the head's skeleton is.
      const double extent = subtree_extent(tree, v, w);
      const bool short_side = extent < o.spur_extent * D || extent < o.spur_ratio * walked;
      const double weight = part_weight(tree, w, v);
      const bool light_side = weight < o.spur_share * tree.total_weight() ||
                              weight < o.spur_ratio * part_weight(tree, P[k - 1], v);
      if (!short_side || !light_side) small = false;
    }
    if (!small) {
      root = v;
      break;
    }
  }
  t.limb_root = root;
  for (size_t k = 1; k < P.size(); ++k)
    if (P[k] == root) t.limb_first = P[k - 1];
  t.limb_len = tree.distance(node, root) / D;
  t.limb_share = root == node ? 0.0 : part_weight(tree, node, root) / tree.total_weight();
  double r = 0;
  int cnt = 0;
  for (int v : P) {
    if (v == root) break;
    r += s.nodes[static_cast<size_t>(v)].radius;
    ++cnt;
  }
  if (cnt > 0 && tree.median_radius() > 0 && r > 0) {
    t.logr = std::log((r / cnt) / tree.median_radius());
    t.has_radius = std::isfinite(t.logr);
  }
  t.unmatched_cost = o.unmatched_base + o.unmatched_length * std::min(t.len, 0.5) +
                     o.unmatched_share * std::min(t.share, 0.3);
  return t;
}

int count_ids(const std::vector<int>& ids) {
  return ids.empty() ? 0 : *std::max_element(ids.begin(), ids.end()) + 1;
}

/// Robust (capped) squared residual.
double rho(double x) { return std::min(x * x, 9.0); }

/// Length, share and radius of one "extent" of a terminal: its own branch or its limb.
struct Extent {
  double len, share, logr;
  bool has_radius;
};

double extent_cost(const Extent& a, const Extent& b, const SkelmatchOptions& o) {
  double ss = o.sigma_share_base + o.sigma_share_relative * std::max(a.share, b.share);
  double c = rho((a.len - b.len) / o.sigma_length) + rho((a.share - b.share) / ss);
  if (a.has_radius && b.has_radius) c += rho((a.logr - b.logr) / o.sigma_radius);
  return c;
}

/// Mean squared residual of the best-agreeing combination of own branch and limb extents (a
/// toe's limb may agree with a leg's own branch).
double extent_residual(const TerminalInfo& a, const TerminalInfo& b, const SkelmatchOptions& o) {
  const Extent ea[2] = {{a.len, a.share, a.own_logr, a.has_own_radius},
                        {a.limb_len, a.limb_share, a.logr, a.has_radius}};
  const Extent eb[2] = {{b.len, b.share, b.own_logr, b.has_own_radius},
                        {b.limb_len, b.limb_share, b.logr, b.has_radius}};
  double best = std::numeric_limits<double>::infinity();
  for (const Extent& x : ea)
    for (const Extent& y : eb) best = std::min(best, extent_cost(x, y, o));
  const bool radius = (a.has_radius || a.has_own_radius) && (b.has_radius || b.has_own_radius);
  return best / (radius ? 3.0 : 2.0);
}

/// How much two terminals of one skeleton look like a symmetric pair (two arms, two front
/// legs, two horns), in [0, 1]: they have nearly the same tree distances to the other
/// terminals, as sorted lists (a symmetry swaps the others too; relative tolerance), and their
/// branches and limbs agree in length, vertex share and radius (two terminals of one limb: their
/// branches). Different limbs hanging from one junction (a head and an arm) differ in the
/// latter, a head and a tail in the former.
std::vector<std::vector<double>> symmetry_table(const SkeletonTree& tree,
                                                const std::vector<TerminalInfo>& t,
                                                const std::vector<int>& groups,
                                                const SkelmatchOptions& o) {
  const size_t n = t.size();
  std::vector<std::vector<double>> g(n, std::vector<double>(n, 0.0));
  for (size_t a = 0; a < n; ++a)
    for (size_t b = a + 1; b < n; ++b)
      if (t[a].node >= 0 && t[b].node >= 0) g[a][b] = g[b][a] = tree.distance(t[a].node, t[b].node);
  std::vector<std::vector<double>> sim(n, std::vector<double>(n, 0.0));
  for (size_t a = 0; a < n; ++a)
    for (size_t b = a + 1; b < n; ++b) {
      if (t[a].node < 0 || t[b].node < 0) continue;  // a pinned junction
      if (groups[a] == groups[b]) continue;          // toes of one foot: not a symmetric pair
      std::vector<double> pa, pb;
      for (size_t c = 0; c < n; ++c) {
        if (t[c].node < 0 || groups[c] == groups[a] || groups[c] == groups[b]) continue;
        pa.push_back(g[a][c]);
        pb.push_back(g[b][c]);
      }
      std::sort(pa.begin(), pa.end());
      std::sort(pb.begin(), pb.end());
      double geo = 0;
      for (size_t k = 0; k < pa.size(); ++k)
        geo += rho((pa[k] - pb[k]) / (o.symmetry_tolerance * std::max({pa[k], pb[k], 1e-12})));
      if (!pa.empty()) geo /= static_cast<double>(pa.size());
      double ext;
      if (t[a].limb_root == t[b].limb_root && t[a].limb_first == t[b].limb_first) {
        const Extent own_a{t[a].len, t[a].share, t[a].own_logr, t[a].has_own_radius};
        const Extent own_b{t[b].len, t[b].share, t[b].own_logr, t[b].has_own_radius};
        ext =
            extent_cost(own_a, own_b, o) / (t[a].has_own_radius && t[b].has_own_radius ? 3.0 : 2.0);
      } else {
        ext = extent_residual(t[a], t[b], o);
      }
      // Mirror images make about equal angles with the direction from the node where they
      // meet to the body centre (an ear and a snout do not, though alike in all else).
      double ang = 0;
      const int m = tree.median(t[a].node, t[b].node, tree.centre());
      const Eigen::Vector3d axis = tree.position(tree.centre()) - tree.position(m);
      const Eigen::Vector3d ua = tree.position(t[a].node) - tree.position(m);
      const Eigen::Vector3d ub = tree.position(t[b].node) - tree.position(m);
      if (axis.norm() > 0 && ua.norm() > 0 && ub.norm() > 0) {
        const double ca = std::clamp(ua.dot(axis) / (ua.norm() * axis.norm()), -1.0, 1.0);
        const double cb = std::clamp(ub.dot(axis) / (ub.norm() * axis.norm()), -1.0, 1.0);
        ang = rho((std::acos(ca) - std::acos(cb)) / o.symmetry_angle);
      }
      const double r = (geo + ext + ang) / 3.0;
      sim[a][b] = sim[b][a] = std::exp(-r / o.symmetry_temperature);
    }
  // Only mutually best pairs count (between limb groups: the toes of a foot act as one), with
  // a strength ramping from 0 at symmetry_low to 1 at symmetry_high. A bull's horns are its
  // most similar pair even if its legs also resemble its horns somewhat; mid-range
  // resemblances are not structure to preserve.
  const size_t ng = static_cast<size_t>(count_ids(groups));
  std::vector<std::vector<double>> G(ng, std::vector<double>(ng, 0.0));
  for (size_t a = 0; a < n; ++a)
    for (size_t b = 0; b < n; ++b) {
      double& x = G[static_cast<size_t>(groups[a])][static_cast<size_t>(groups[b])];
      x = std::max(x, sim[a][b]);
    }
  std::vector<double> best(ng, 0.0);
  for (size_t x = 0; x < ng; ++x)
    for (size_t y = 0; y < ng; ++y) best[x] = std::max(best[x], G[x][y]);
  std::vector<std::vector<double>> pairs(n, std::vector<double>(n, 0.0));
  const double span = std::max(1e-9, o.symmetry_high - o.symmetry_low);
  for (size_t a = 0; a < n; ++a)
    for (size_t b = 0; b < n; ++b) {
      const size_t x = static_cast<size_t>(groups[a]), y = static_cast<size_t>(groups[b]);
      if (x == y || G[x][y] < best[x] || G[x][y] < best[y]) continue;
      pairs[a][b] = std::clamp((sim[a][b] - o.symmetry_low) / span, 0.0, 1.0);
    }
  return pairs;
}

/// Mean of the squared, capped descriptor residuals: eccentricity and centre distance, and
/// length, vertex share and radius of the best-agreeing combination of own branch and limb
/// on either side (a toe's limb may match a leg's own branch, an ear's branch an ear's).
double unary_cost(const TerminalInfo& a, const TerminalInfo& b, const SkelmatchOptions& o) {
  const bool radius = (a.has_radius || a.has_own_radius) && (b.has_radius || b.has_own_radius);
  // extent_residual is the best extent cost divided by its term count.
  const double best = extent_residual(a, b, o) * (radius ? 3.0 : 2.0);
  double sum = rho((a.ecc - b.ecc) / o.sigma_eccentricity) +
               rho((a.dcore - b.dcore) / o.sigma_eccentricity) + best;
  return sum / (radius ? 5.0 : 4.0);
}

/// Normalised triple product of the directions of a, b, c from their median node, in [-1, 1].
double orientation(const SkeletonTree& tree, int a, int b, int c) {
  const Eigen::Vector3d m = tree.position(tree.median(a, b, c));
  Eigen::Vector3d va = tree.position(a) - m, vb = tree.position(b) - m, vc = tree.position(c) - m;
  double na = va.norm(), nb = vb.norm(), nc = vc.norm();
  if (na <= 0 || nb <= 0 || nc <= 0) return 0;
  double o = va.dot(vb.cross(vc)) / (na * nb * nc);
  return std::isfinite(o) ? o : 0.0;
}

/// Table of orientation() for every ordered triple of a node list.
class OrientationTable {
 public:
  OrientationTable(const SkeletonTree& tree, const std::vector<int>& nodes)
      : n_(nodes.size()), v_(n_ * n_ * n_, 0.0f) {
    for (size_t a = 0; a < n_; ++a)
      for (size_t b = a + 1; b < n_; ++b)
        for (size_t c = b + 1; c < n_; ++c) {
          float o = static_cast<float>(orientation(tree, nodes[a], nodes[b], nodes[c]));
          set(a, b, c, o);
          set(b, c, a, o);
          set(c, a, b, o);
          set(b, a, c, -o);
          set(a, c, b, -o);
          set(c, b, a, -o);
        }
  }
  double operator()(size_t a, size_t b, size_t c) const { return v_[(a * n_ + b) * n_ + c]; }

 private:
  void set(size_t a, size_t b, size_t c, float o) { v_[(a * n_ + b) * n_ + c] = o; }
  size_t n_;
  std::vector<float> v_;
};

/// Groups terminals of one limb that lie close together (same limb, chained by tree distances
/// below spur_extent * D): the toes of a foot, the fingers of a hand. Not the snout and the
/// ears of a head: those are separate features of one limb. Returns a group id per terminal
/// (ids 0.., by first member).
std::vector<int> limb_groups(const SkeletonTree& tree, const std::vector<TerminalInfo>& t,
                             const SkelmatchOptions& o) {
  std::vector<int> g(t.size());
  std::iota(g.begin(), g.end(), 0);
  std::function<int(int)> find = [&](int x) {
    return g[static_cast<size_t>(x)] == x
               ? x
               : g[static_cast<size_t>(x)] = find(g[static_cast<size_t>(x)]);
  };
  for (size_t a = 0; a < t.size(); ++a)
    for (size_t b = a + 1; b < t.size(); ++b)
      if (t[a].node >= 0 && t[b].node >= 0 && t[a].limb_root == t[b].limb_root &&
          t[a].limb_first == t[b].limb_first &&
          tree.distance(t[a].node, t[b].node) < o.spur_extent * tree.D()) {
        int x = find(static_cast<int>(a)), y = find(static_cast<int>(b));
        if (x != y) g[static_cast<size_t>(std::max(x, y))] = std::min(x, y);
      }
  std::vector<int> id(t.size(), -1), out(t.size());
  int next = 0;
  for (size_t a = 0; a < t.size(); ++a) {
    int r = find(static_cast<int>(a));
    if (id[static_cast<size_t>(r)] < 0) id[static_cast<size_t>(r)] = next++;
    out[a] = id[static_cast<size_t>(r)];
  }
  return out;
}

/// Limb id per terminal (ids 0.., by first member): terminals whose limbs are one subtree (same
/// limb root, same first node). Terminals whose limb is empty are a limb each.
std::vector<int> limb_ids(const std::vector<TerminalInfo>& t) {
  std::vector<int> out(t.size(), -1);
  int next = 0;
  for (size_t a = 0; a < t.size(); ++a) {
    for (size_t b = 0; b < a && out[a] < 0; ++b)
      if (t[a].limb_first >= 0 && t[a].limb_root == t[b].limb_root &&
          t[a].limb_first == t[b].limb_first)
        out[a] = out[b];
    if (out[a] < 0) out[a] = next++;
  }
  return out;
}

struct Terms {
  double unary = 0, pairwise = 0, orientation = 0, unmatched = 0;
  double total() const { return unary + pairwise + orientation + unmatched; }
};

struct Elector {
  double cost = 0;
  Terms terms;
  std::vector<int> assign;  ///< per free source terminal: free target index or -1
};

bool elector_less(const Elector& a, const Elector& b) {
  if (a.cost != b.cost) return a.cost < b.cost;
  return a.assign < b.assign;
}

class Search {
 public:
  Search(const SkelmatchOptions& o, const SkeletonTree& S, const SkeletonTree& T,
         const std::vector<std::pair<int, int>>& pins)
      : o_(o), S_(S), T_(T) {
    std::vector<char> pinned_s(static_cast<size_t>(S.size()), 0),
        pinned_t(static_cast<size_t>(T.size()), 0);
    for (const auto& p : pins) {
      pinned_s[static_cast<size_t>(p.first)] = 1;
      pinned_t[static_cast<size_t>(p.second)] = 1;
    }
    auto collect = [&](const SkeletonTree& tree, const std::vector<char>& pinned) {
      std::vector<TerminalInfo> infos;
      for (int v : tree.skeleton().terminals)
        if (!pinned[static_cast<size_t>(v)]) infos.push_back(describe_terminal(tree, v, o));
      std::stable_sort(infos.begin(), infos.end(),
                       [](const TerminalInfo& a, const TerminalInfo& b) {
                         if (a.unmatched_cost != b.unmatched_cost)
                           return a.unmatched_cost > b.unmatched_cost;
                         return a.node < b.node;
                       });
      if (static_cast<int>(infos.size()) > o.max_terminals)
        infos.resize(static_cast<size_t>(std::max(0, o.max_terminals)));
      return infos;
    };
    src_ = collect(S, pinned_s);
    tgt_ = collect(T, pinned_t);
    nfs_ = src_.size();
    nft_ = tgt_.size();
    for (const auto& t : src_) nodes_s_.push_back(t.node);
    for (const auto& t : tgt_) nodes_t_.push_back(t.node);
    gsrc_ = limb_groups(S, src_, o);
    gtgt_ = limb_groups(T, tgt_, o);
    ngs_ = static_cast<size_t>(count_ids(gsrc_));
    ngt_ = static_cast<size_t>(count_ids(gtgt_));
    lsrc_ = limb_ids(src_);
    ltgt_ = limb_ids(tgt_);
    // A limb none of whose terminals is matched costs what the limb is worth beyond what its
    // terminals already cost (dropping a whole camel leg is not as cheap as its toe stubs).
    auto extras = [&](const std::vector<TerminalInfo>& v, const std::vector<int>& g) {
      const size_t n = static_cast<size_t>(count_ids(g));
      std::vector<double> len(n, 0.0), share(n, 0.0), own(n, 0.0), extra(n, 0.0);
      for (size_t k = 0; k < v.size(); ++k) {
        size_t a = static_cast<size_t>(g[k]);
        len[a] = std::max(len[a], v[k].limb_len);
        share[a] = std::max(share[a], v[k].limb_share);
        own[a] += v[k].unmatched_cost;
      }
      for (size_t a = 0; a < n; ++a)
        extra[a] = std::max(0.0, o.unmatched_base + o.unmatched_length * std::min(len[a], 0.5) +
                                     o.unmatched_share * std::min(share[a], 0.3) - own[a]);
      return extra;
    };
    // Twins: near-identical terminals of one limb (the two toes of a camel's foot). Matching
    // either is equivalent, so a later twin may only be matched when its earlier twin is,
    // which removes the equivalent duplicates from the search.
    auto twins = [&](const SkeletonTree& tree, const std::vector<TerminalInfo>& v,
                     const std::vector<int>& g) {
      std::vector<int> prev(v.size(), -1);
      for (size_t b = 0; b < v.size(); ++b)
        for (size_t a = 0; a < b && prev[b] < 0; ++a)
          if (g[a] == g[b] && tree.distance(v[a].node, v[b].node) < o.spur_extent * tree.D() &&
              unary_cost(v[a], v[b], o) < 0.25)
            prev[b] = static_cast<int>(a);
      return prev;
    };
    twin_s_ = twins(S, src_, gsrc_);
    twin_t_ = twins(T, tgt_, gtgt_);
    lextra_s_ = extras(src_, lsrc_);
    lextra_t_ = extras(tgt_, ltgt_);
    llast_s_.assign(lextra_s_.size(), 0);
    for (size_t i = 0; i < nfs_; ++i) llast_s_[static_cast<size_t>(lsrc_[i])] = i;
    for (const auto& p : pins) {
      nodes_s_.push_back(p.first);
      nodes_t_.push_back(p.second);
      pins_.push_back({nodes_s_.size() - 1, nodes_t_.size() - 1});
    }
    // The relational terms are means over each pair's relations, so their weights depend on
    // the final number of pairs k; partial costs use the smallest possible weights (those of
    // the largest possible k), which keeps the search's bounds admissible.
    k_max_ = std::max(3, static_cast<int>(pins.size() + std::min(nfs_, nft_)));
    wp_min_ = pair_weight(k_max_);
    wo_min_ = orientation_weight(k_max_);
    auto geo = [](const SkeletonTree& tree, const std::vector<int>& nodes) {
      std::vector<std::vector<double>> g(nodes.size(), std::vector<double>(nodes.size(), 0.0));
      for (size_t a = 0; a < nodes.size(); ++a)
        for (size_t b = a + 1; b < nodes.size(); ++b)
          g[a][b] = g[b][a] = tree.distance(nodes[a], nodes[b]) / tree.D();
      return g;
    };
    gs_ = geo(S, nodes_s_);
    gt_ = geo(T, nodes_t_);
    os_ = std::make_unique<OrientationTable>(S, nodes_s_);
    ot_ = std::make_unique<OrientationTable>(T, nodes_t_);

    // Symmetric pairs among all terminals taking part, the pinned ones included (after the
    // free ones, as in nodes_s_ / nodes_t_); pinned junctions take no part (node -1).
    auto with_pins = [&](const SkeletonTree& tree, const std::vector<TerminalInfo>& free,
                         bool source) {
      std::vector<TerminalInfo> all = free;
      const std::vector<int>& terms = tree.skeleton().terminals;
      for (const auto& p : pins) {
        const int v = source ? p.first : p.second;
        if (std::find(terms.begin(), terms.end(), v) != terms.end()) {
          all.push_back(describe_terminal(tree, v, o));
        } else {
          TerminalInfo none;
          none.node = -1;
          all.push_back(none);
        }
      }
      return all;
    };
    const std::vector<TerminalInfo> all_s = with_pins(S, src_, true);
    const std::vector<TerminalInfo> all_t = with_pins(T, tgt_, false);
    sym_s_ = symmetry_table(S, all_s, limb_groups(S, all_s, o), o);
    sym_t_ = symmetry_table(T, all_t, limb_groups(T, all_t, o), o);
    auto strongest = [](const std::vector<std::vector<double>>& p) {
      std::vector<double> h(p.size(), 0.0);
      for (size_t a = 0; a < p.size(); ++a)
        for (double x : p[a]) h[a] = std::max(h[a], x);
      return h;
    };
    has_s_ = strongest(sym_s_);
    has_t_ = strongest(sym_t_);
    cu_.assign(nfs_, std::vector<double>(nft_, 0.0));
    cand_.assign(nfs_, {});
    for (size_t i = 0; i < nfs_; ++i) {
      for (size_t j = 0; j < nft_; ++j) cu_[i][j] = unary_cost(src_[i], tgt_[j], o);
      std::vector<int> c(nft_);
      std::iota(c.begin(), c.end(), 0);
      std::stable_sort(c.begin(), c.end(), [&](int a, int b) {
        return cu_[i][static_cast<size_t>(a)] < cu_[i][static_cast<size_t>(b)];
      });
      if (static_cast<int>(c.size()) > o.candidates_per_terminal)
        c.resize(static_cast<size_t>(std::max(0, o.candidates_per_terminal)));
      cand_[i] = c;
    }
    lb_rest_.assign(nfs_ + 1, 0.0);
    for (size_t d = nfs_; d-- > 0;) {
      double m = src_[d].unmatched_cost;
      for (int j : cand_[d]) m = std::min(m, cu_[d][static_cast<size_t>(j)]);
      lb_rest_[d] = lb_rest_[d + 1] + m;
    }
    tsorted_.resize(nft_);
    std::iota(tsorted_.begin(), tsorted_.end(), 0);
    std::stable_sort(tsorted_.begin(), tsorted_.end(), [&](int a, int b) {
      return tgt_[static_cast<size_t>(a)].unmatched_cost <
             tgt_[static_cast<size_t>(b)].unmatched_cost;
    });
  }

  void run() {
    assign_.assign(nfs_, -1);
    used_.assign(nft_, 0);
    lmatched_s_.assign(lextra_s_.size(), 0);
    gpartner_s_.assign(ngs_, -1);
    gpartner_t_.assign(ngt_, -1);
    matched_ = pins_;
    dfs(0, Terms());
  }

  /// Voting; returns the chosen assignment and per-pair vote shares. Electors vote for limb
  /// correspondences (groups of terminals: toes of one foot, fingers of one hand), so that
  /// equivalent choices inside a group do not split the vote; inside a group pair the member
  /// pairs with the most individual votes are taken.
  std::vector<int> vote(std::vector<double>* share) const {
    std::vector<int> result(nfs_, -1);
    share->assign(nfs_, 0.0);
    if (electors_.empty()) return result;
    const double c0 = electors_.front().cost;
    const size_t ngs = ngs_, ngt = ngt_;  // group counts
    std::vector<std::vector<double>> V(nfs_, std::vector<double>(nft_ + 1, 0.0));
    std::vector<double> vtnone(nft_, 0.0);
    std::vector<std::vector<double>> G(ngs, std::vector<double>(ngt, 0.0));
    std::vector<double> gsnone(ngs, 0.0), gtnone(ngt, 0.0);
    double wsum = 0;
    for (const auto& e : electors_) {
      const double w = std::exp(-(e.cost - c0) / std::max(1e-9, o_.vote_temperature));
      wsum += w;
      std::vector<char> tused(nft_, 0), gs_used(ngs, 0), gt_used(ngt, 0);
      std::vector<std::vector<char>> gpair(ngs, std::vector<char>(ngt, 0));
      for (size_t i = 0; i < nfs_; ++i) {
        int j = e.assign[i];
        V[i][j < 0 ? nft_ : static_cast<size_t>(j)] += w;
        if (j < 0) continue;
        tused[static_cast<size_t>(j)] = 1;
        size_t a = static_cast<size_t>(gsrc_[i]),
               b = static_cast<size_t>(gtgt_[static_cast<size_t>(j)]);
        gs_used[a] = gt_used[b] = 1;
        gpair[a][b] = 1;
      }
      for (size_t j = 0; j < nft_; ++j)
        if (!tused[j]) vtnone[j] += w;
      for (size_t a = 0; a < ngs; ++a) {
        if (!gs_used[a]) gsnone[a] += w;
        for (size_t b = 0; b < ngt; ++b)
          if (gpair[a][b]) G[a][b] += w;
      }
      for (size_t b = 0; b < ngt; ++b)
        if (!gt_used[b]) gtnone[b] += w;
    }
    struct Item {
      double g, v;
      size_t i, j;
    };
    std::vector<Item> items;
    for (size_t i = 0; i < nfs_; ++i)
      for (size_t j = 0; j < nft_; ++j)
        if (V[i][j] > 0)
          items.push_back(
              {G[static_cast<size_t>(gsrc_[i])][static_cast<size_t>(gtgt_[j])], V[i][j], i, j});
    std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
      if (a.g != b.g) return a.g > b.g;
      if (a.v != b.v) return a.v > b.v;
      if (a.i != b.i) return a.i < b.i;
      return a.j < b.j;
    });
    std::vector<char> sdone(nfs_, 0), tdone(nft_, 0);
    std::vector<int> gs_partner(ngs, -1), gt_partner(ngt, -1);
    for (const auto& it : items) {
      if (sdone[it.i] || tdone[it.j]) continue;
      const int a = gsrc_[it.i], b = gtgt_[it.j];
      const bool first =
          gs_partner[static_cast<size_t>(a)] < 0 && gt_partner[static_cast<size_t>(b)] < 0;
      if (first) {
        // A new limb pair: the group vote must beat leaving either limb unmatched.
        if (it.g < gsnone[static_cast<size_t>(a)] || it.g < gtnone[static_cast<size_t>(b)])
          continue;
      } else {
        // A further member pair of an already matched limb pair (e.g. toe to toe): needs its
        // own majority.
        if (gs_partner[static_cast<size_t>(a)] != b || gt_partner[static_cast<size_t>(b)] != a)
          continue;
        if (it.v < V[it.i][nft_] || it.v < vtnone[it.j]) continue;
      }
      sdone[it.i] = tdone[it.j] = 1;
      gs_partner[static_cast<size_t>(a)] = b;
      gt_partner[static_cast<size_t>(b)] = a;
      result[it.i] = static_cast<int>(it.j);
      (*share)[it.i] = (first ? it.g : it.v) / wsum;
    }
    return result;
  }

  /// Weighted share of the electors that match free source terminal i to free target j.
  double pair_share(size_t i, int j) const {
    if (electors_.empty()) return 0;
    double w = 0, hit = 0;
    for (const auto& e : electors_) {
      double x = std::exp(-(e.cost - electors_.front().cost) / std::max(1e-9, o_.vote_temperature));
      w += x;
      if (e.assign[i] == j) hit += x;
    }
    return hit / w;
  }

  /// Full cost of an assignment (the same as the search's incremental sum).
  Terms evaluate(const std::vector<int>& assign) const {
    Terms t;
    std::vector<std::pair<size_t, size_t>> m = pins_;
    std::vector<char> used(nft_, 0);
    std::vector<char> ls_hit(lextra_s_.size(), 0), lt_hit(lextra_t_.size(), 0);
    for (size_t i = 0; i < nfs_; ++i)
      if (assign[i] >= 0) {
        ls_hit[static_cast<size_t>(lsrc_[i])] = 1;
        lt_hit[static_cast<size_t>(ltgt_[static_cast<size_t>(assign[i])])] = 1;
      }
    for (size_t a = 0; a < lextra_s_.size(); ++a)
      if (!ls_hit[a]) t.unmatched += lextra_s_[a];
    for (size_t b = 0; b < lextra_t_.size(); ++b)
      if (!lt_hit[b]) t.unmatched += lextra_t_[b];
    for (size_t i = 0; i < nfs_; ++i) {
      int j = assign[i];
      if (j < 0) {
        t.unmatched += src_[i].unmatched_cost;
        continue;
      }
      used[static_cast<size_t>(j)] = 1;
      t.unary += cu_[i][static_cast<size_t>(j)];
      Terms inc = relations(i, static_cast<size_t>(j), m);
      t.pairwise += inc.pairwise;
      t.orientation += inc.orientation;
      m.push_back({i, static_cast<size_t>(j)});
    }
    for (size_t j = 0; j < nft_; ++j)
      if (!used[j]) t.unmatched += tgt_[j].unmatched_cost;
    return finalize(t, static_cast<int>(m.size()));
  }

  /// Per-pair diagnostics and global agreement measures of an assignment.
  json diagnostics(const std::vector<int>& assign, const std::vector<double>& share) const {
    std::vector<std::pair<size_t, size_t>> m = pins_;
    for (size_t i = 0; i < nfs_; ++i)
      if (assign[i] >= 0) m.push_back({i, static_cast<size_t>(assign[i])});
    double gerr = 0;
    int gcount = 0;
    for (size_t p = 0; p < m.size(); ++p)
      for (size_t q = p + 1; q < m.size(); ++q) {
        gerr += std::abs(gs_[m[p].first][m[q].first] - gt_[m[p].second][m[q].second]);
        ++gcount;
      }
    double agree = 0, wtot = 0;
    for (size_t p = 0; p < m.size(); ++p)
      for (size_t q = p + 1; q < m.size(); ++q)
        for (size_t r = q + 1; r < m.size(); ++r) {
          double a = (*os_)(m[p].first, m[q].first, m[r].first);
          double b = (*ot_)(m[p].second, m[q].second, m[r].second);
          double w = std::min(std::abs(a), std::abs(b));
          wtot += w;
          if (a * b > 0) agree += w;
        }
    json pairs = json::array();
    for (size_t i = 0; i < nfs_; ++i) {
      if (assign[i] < 0) continue;
      size_t j = static_cast<size_t>(assign[i]);
      std::vector<std::pair<size_t, size_t>> others;
      for (const auto& x : m)
        if (x.first != i) others.push_back(x);
      Terms r = finalize(relations(i, j, others), static_cast<int>(m.size()));
      pairs.push_back({{"source", src_[i].node},
                       {"target", tgt_[j].node},
                       {"unary", cu_[i][j]},
                       {"pairwise", r.pairwise},
                       {"orientation", r.orientation},
                       {"votes", share[i]}});
    }
    std::stable_sort(pairs.begin(), pairs.end(), [](const json& a, const json& b) {
      return a["source"].get<int>() < b["source"].get<int>();
    });
    json d = {{"pairs", pairs},
              {"geodesic_error_mean", gcount ? gerr / gcount : 0.0},
              {"orientation_agreement", wtot > 0 ? agree / wtot : 1.0}};
    return d;
  }

  size_t nfs() const { return nfs_; }
  int source_node(size_t i) const { return src_[i].node; }
  int target_node(size_t j) const { return tgt_[j].node; }
  const std::vector<Elector>& electors() const { return electors_; }
  long expansions() const { return expansions_; }
  bool complete() const { return !aborted_; }
  /// Weight of one pairwise relation when k pairs are matched: each pair carries the mean of
  /// its k - 1 relations.
  static double pair_weight(int k) { return k >= 2 ? 2.0 / (k - 1) : 0.0; }
  /// Weight of one triple: each pair carries the mean over its (k-1)(k-2)/2 triples.
  double orientation_weight(int k) const {
    return k >= 3 ? o_.orientation_weight * 3.0 / (0.5 * (k - 1) * (k - 2)) : 0.0;
  }
  /// Partial cost (raw relation sums at the smallest weights): a lower bound of the final one.
  double bound_total(const Terms& raw) const {
    return raw.unary + raw.unmatched + wp_min_ * raw.pairwise + wo_min_ * raw.orientation;
  }
  /// Final terms of k matched pairs from raw relation sums.
  Terms finalize(Terms raw, int k) const {
    raw.pairwise *= pair_weight(k);
    raw.orientation *= orientation_weight(k);
    return raw;
  }
  json descriptors() const {
    auto one = [](const std::vector<TerminalInfo>& v, const std::vector<int>& groups,
                  const std::vector<int>& limbs, const std::vector<std::vector<double>>& sym) {
      json a = json::array();
      for (size_t k = 0; k < v.size(); ++k) {
        const TerminalInfo& t = v[k];
        json partners = json::object();
        for (size_t q = 0; q < v.size(); ++q)
          if (sym[k][q] > 0) partners[std::to_string(v[q].node)] = sym[k][q];
        a.push_back({{"node", t.node},
                     {"eccentricity", t.ecc},
                     {"centre_distance", t.dcore},
                     {"branch_length", t.len},
                     {"vertex_share", t.share},
                     {"limb_root", t.limb_root},
                     {"limb_group", groups[k]},
                     {"limb", limbs[k]},
                     {"limb_length", t.limb_len},
                     {"limb_share", t.limb_share},
                     {"log_radius", t.has_radius ? json(t.logr) : json(nullptr)},
                     {"own_log_radius", t.has_own_radius ? json(t.own_logr) : json(nullptr)},
                     {"symmetric_with", partners},
                     {"unmatched_cost", t.unmatched_cost}});
      }
      std::stable_sort(a.begin(), a.end(), [](const json& x, const json& y) {
        return x["node"].get<int>() < y["node"].get<int>();
      });
      return a;
    };
    return {{"source", one(src_, gsrc_, lsrc_, sym_s_)},
            {"target", one(tgt_, gtgt_, ltgt_, sym_t_)}};
  }

 private:
  /// Cost of the relation between pairs (i, j) and (a, b): their skeleton-geodesic distances
  /// (units of D) should agree, within a tolerance growing with the distance, and so should
  /// their symmetric-pair structure.
  double relation(size_t i, size_t j, size_t a, size_t b) const {
    const double gs = gs_[i][a], gt = gt_[j][b];
    double c = rho((gs - gt) / (o_.sigma_geodesic + o_.sigma_geodesic_relative * std::max(gs, gt)));
    // Symmetric pairs map to symmetric pairs (arms to arms, not an arm and the head). Only a
    // contradiction costs: a pair on one side whose partners on the other side belong to other
    // pairs (a missed pair on one side, e.g. a lifted leg, does not).
    if (o_.symmetry_weight > 0) {
      const double ps = sym_s_[i][a], pt = sym_t_[j][b];
      const double c1 = ps * std::max(0.0, std::max(has_t_[j], has_t_[b]) - pt);
      const double c2 = pt * std::max(0.0, std::max(has_s_[i], has_s_[a]) - ps);
      c += o_.symmetry_weight * std::max(c1, c2);
    }
    return c;
  }

  /// Pairwise and orientation cost of adding pair (i, j) to the matched list m.
  Terms relations(size_t i, size_t j, const std::vector<std::pair<size_t, size_t>>& m) const {
    Terms t;
    double pw = 0, ori = 0;
    for (size_t p = 0; p < m.size(); ++p) {
      pw += relation(i, j, m[p].first, m[p].second);
      if (o_.orientation_weight <= 0) continue;
      for (size_t q = p + 1; q < m.size(); ++q) {
        double a = (*os_)(i, m[p].first, m[q].first);
        double b = (*ot_)(j, m[p].second, m[q].second);
        if (a * b < 0)
          ori += std::min(1.0, std::min(std::abs(a), std::abs(b)) / o_.orientation_conditioning);
      }
    }
    t.pairwise = pw;  // raw sums; see finalize()
    t.orientation = ori;
    return t;
  }

  /// Admissible bound of the cost still to come, the larger of two relaxations. (1) Every
  /// undecided source terminal costs at least the cheaper of staying unmatched and its best
  /// free candidate, plus the unmatched costs of the targets that must stay free
  /// (target_bound). (2) Every free target terminal costs its unmatched cost (and a target limb
  /// none of whose terminals is matched its extra cost), and every undecided source terminal at
  /// least the cheaper of staying unmatched and its best free candidate minus what matching
  /// that candidate saves (candidates may be shared). In both, a source limb whose undecided
  /// terminals all prefer staying unmatched pays the cheaper of its extra cost and matching one
  /// of them. Candidate costs count the pairwise relations to the pairs matched so far at the
  /// weight `wp` (later relations and the orientation term only add).
  double rest_bound(size_t depth, double wp) const {
    double lb1 = target_bound(depth), lb2 = 0, smax = 0;
    std::vector<char> lt_hit(lextra_t_.size(), 0);
    for (size_t j = 0; j < nft_; ++j)
      if (used_[j]) lt_hit[static_cast<size_t>(ltgt_[j])] = 1;
    for (size_t b = 0; b < lextra_t_.size(); ++b)
      if (!lt_hit[b]) lb2 += lextra_t_[b];
    auto saving = [&](size_t j) {
      const size_t b = static_cast<size_t>(ltgt_[j]);
      return tgt_[j].unmatched_cost + (lt_hit[b] ? 0.0 : lextra_t_[b]);
    };
    for (size_t j = 0; j < nft_; ++j)
      if (!used_[j]) {
        lb2 += tgt_[j].unmatched_cost;
        smax = std::max(smax, saving(j));
      }
    // Per source limb: sums of the members' bounds, and the least extra cost of matching one.
    const size_t nl = lextra_s_.size();
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> sum1(nl, 0.0), sum2(nl, 0.0), step1(nl, inf), step2(nl, inf);
    std::vector<char> any(nl, 0);
    const size_t m = matched_.size();
    for (size_t d = depth; d < nfs_; ++d) {
      const double u = src_[d].unmatched_cost;
      double b1 = inf, b2 = inf;  // best match values of the two relaxations
      for (int j : cand_[d]) {    // ascending unary cost
        const size_t jj = static_cast<size_t>(j);
        if (cu_[d][jj] >= std::min(u, b1) && cu_[d][jj] - smax >= std::min(u, b2)) break;
        if (used_[jj]) continue;
        const double sv = saving(jj);
        const double limit = std::max(std::min(u, b1), std::min(u, b2) + sv);
        double c = cu_[d][jj];
        for (size_t p = 0; p < m && c < limit; ++p)
          c += wp * relation(d, jj, matched_[p].first, matched_[p].second);
        b1 = std::min(b1, c);
        b2 = std::min(b2, c - sv);
      }
      const size_t limb = static_cast<size_t>(lsrc_[d]);
      sum1[limb] += std::min(u, b1);
      sum2[limb] += std::min(u, b2);
      step1[limb] = std::min(step1[limb], std::max(0.0, b1 - u));
      step2[limb] = std::min(step2[limb], std::max(0.0, b2 - u));
      any[limb] = 1;
    }
    for (size_t a = 0; a < nl; ++a) {
      if (!any[a]) continue;
      lb1 += sum1[a];
      lb2 += sum2[a];
      if (lmatched_s_[a] == 0) {
        lb1 += std::min(lextra_s_[a], step1[a]);
        lb2 += std::min(lextra_s_[a], step2[a]);
      }
    }
    return std::max(lb1, lb2);
  }

  double target_bound(size_t depth) const {
    size_t used = 0;
    for (char u : used_) used += u;
    size_t unused = nft_ - used, remaining = nfs_ - depth;
    if (unused <= remaining) return 0;
    size_t need = unused - remaining;
    double lb = 0;
    for (int j : tsorted_) {
      if (need == 0) break;
      if (used_[static_cast<size_t>(j)]) continue;
      lb += tgt_[static_cast<size_t>(j)].unmatched_cost;
      --need;
    }
    return lb;
  }

  void dfs(size_t depth, const Terms& terms) {
    if (aborted_) return;
    if (++expansions_ > o_.search_budget) {
      aborted_ = true;
      return;
    }
    // At most k_final pairs can come out of this node; the relation weights only shrink with
    // the number of pairs, so those of k_final bound the final cost from below.
    const int k_final = std::min(k_max_, static_cast<int>(matched_.size() + (nfs_ - depth)));
    const double wp = pair_weight(std::max(3, k_final)),
                 wo = orientation_weight(std::max(3, k_final));
    const double cost =
        terms.unary + terms.unmatched + wp * terms.pairwise + wo * terms.orientation;
    double bound = cost + lb_rest_[depth] + target_bound(depth);
    if (!electors_.empty()) bound = cost + rest_bound(depth, wp);
    if (!electors_.empty()) {
      if (static_cast<int>(electors_.size()) >= o_.electors &&
          bound > electors_.back().cost + 1e-12)
        return;
      if (bound > electors_.front().cost + o_.elector_window) return;
    }
    if (depth == nfs_) {
      Elector e;
      e.terms = terms;
      std::vector<char> lt_hit(lextra_t_.size(), 0);
      for (size_t j = 0; j < nft_; ++j) {
        if (!used_[j])
          e.terms.unmatched += tgt_[j].unmatched_cost;
        else
          lt_hit[static_cast<size_t>(ltgt_[j])] = 1;
      }
      for (size_t b = 0; b < lextra_t_.size(); ++b)
        if (!lt_hit[b]) e.terms.unmatched += lextra_t_[b];
      e.terms = finalize(e.terms, static_cast<int>(matched_.size()));
      e.cost = e.terms.total();
      e.assign = assign_;
      auto pos = std::lower_bound(electors_.begin(), electors_.end(), e, elector_less);
      electors_.insert(pos, std::move(e));
      if (static_cast<int>(electors_.size()) > std::max(1, o_.electors)) electors_.pop_back();
      while (electors_.size() > 1 &&
             electors_.back().cost > electors_.front().cost + o_.elector_window)
        electors_.pop_back();
      return;
    }
    struct Option {
      double inc;
      int j;
      Terms t;
    };
    std::vector<Option> options;
    const size_t g = static_cast<size_t>(gsrc_[depth]);
    const bool twin_blocked =
        twin_s_[depth] >= 0 && assign_[static_cast<size_t>(twin_s_[depth])] < 0;
    for (int j : cand_[depth]) {
      if (twin_blocked) break;
      if (used_[static_cast<size_t>(j)]) continue;
      if (twin_t_[static_cast<size_t>(j)] >= 0 &&
          !used_[static_cast<size_t>(twin_t_[static_cast<size_t>(j)])])
        continue;
      // Terminals of one limb map into one limb: toes of a foot go to toes of one foot.
      const int gt = gtgt_[static_cast<size_t>(j)];
      if (gpartner_s_[g] >= 0 && gpartner_s_[g] != gt) continue;
      if (gpartner_t_[static_cast<size_t>(gt)] >= 0 &&
          gpartner_t_[static_cast<size_t>(gt)] != static_cast<int>(g))
        continue;
      Terms t = relations(depth, static_cast<size_t>(j), matched_);
      t.unary = cu_[depth][static_cast<size_t>(j)];
      options.push_back({bound_total(t), j, t});
    }
    Terms none;
    none.unmatched = src_[depth].unmatched_cost;
    const size_t limb = static_cast<size_t>(lsrc_[depth]);
    if (llast_s_[limb] == depth && lmatched_s_[limb] == 0) none.unmatched += lextra_s_[limb];
    options.push_back({none.total(), -1, none});
    std::stable_sort(options.begin(), options.end(),
                     [](const Option& a, const Option& b) { return a.inc < b.inc; });
    for (const auto& op : options) {
      Terms next = terms;
      next.unary += op.t.unary;
      next.pairwise += op.t.pairwise;
      next.orientation += op.t.orientation;
      next.unmatched += op.t.unmatched;
      assign_[depth] = op.j;
      if (op.j >= 0) {
        used_[static_cast<size_t>(op.j)] = 1;
        matched_.push_back({depth, static_cast<size_t>(op.j)});
        ++lmatched_s_[limb];
      }
      const int saved_s = gpartner_s_[g];
      const size_t gt = op.j >= 0 ? static_cast<size_t>(gtgt_[static_cast<size_t>(op.j)]) : 0;
      const int saved_t = op.j >= 0 ? gpartner_t_[gt] : -1;
      if (op.j >= 0) {
        gpartner_s_[g] = static_cast<int>(gt);
        gpartner_t_[gt] = static_cast<int>(g);
      }
      dfs(depth + 1, next);
      if (op.j >= 0) {
        gpartner_s_[g] = saved_s;
        gpartner_t_[gt] = saved_t;
        used_[static_cast<size_t>(op.j)] = 0;
        matched_.pop_back();
        --lmatched_s_[limb];
      }
      assign_[depth] = -1;
      if (aborted_) return;
    }
  }

  const SkelmatchOptions& o_;
  const SkeletonTree& S_;
  const SkeletonTree& T_;
  std::vector<TerminalInfo> src_, tgt_;
  size_t nfs_ = 0, nft_ = 0;
  std::vector<int> nodes_s_, nodes_t_;
  std::vector<std::pair<size_t, size_t>> pins_;
  int k_max_ = 3;
  double wp_min_ = 1, wo_min_ = 1;
  std::vector<std::vector<double>> gs_, gt_, cu_;
  std::vector<std::vector<double>> sym_s_, sym_t_;  ///< symmetric-pair strengths (free terminals)
  std::vector<double> has_s_, has_t_;               ///< strongest pair of each free terminal
  std::unique_ptr<OrientationTable> os_, ot_;
  std::vector<std::vector<int>> cand_;
  std::vector<int> gsrc_, gtgt_;              ///< limb group of each free terminal
  size_t ngs_ = 0, ngt_ = 0;                  ///< numbers of limb groups
  std::vector<int> lsrc_, ltgt_;              ///< limb of each free terminal
  std::vector<double> lextra_s_, lextra_t_;   ///< extra cost of a wholly unmatched limb
  std::vector<size_t> llast_s_;               ///< last search position of each source limb
  std::vector<int> twin_s_, twin_t_;          ///< the earlier twin of each terminal, or -1
  std::vector<int> lmatched_s_;               ///< DFS: matched members per source limb
  std::vector<int> gpartner_s_, gpartner_t_;  ///< DFS: the group each group is matched into
  std::vector<double> lb_rest_;
  std::vector<int> tsorted_;
  // DFS state.
  std::vector<int> assign_;
  std::vector<char> used_;
  std::vector<std::pair<size_t, size_t>> matched_;
  std::vector<Elector> electors_;
  long expansions_ = 0;
  bool aborted_ = false;
};

json terms_json(const Terms& t) {
  return {{"total", t.total()},
          {"unary", t.unary},
          {"pairwise", t.pairwise},
          {"orientation", t.orientation},
          {"unmatched", t.unmatched}};
}

}  // namespace

TerminalMatching match_terminals(const SkelmatchOptions& options, const SkeletonTree& source,
                                 const SkeletonTree& target,
                                 const std::vector<std::pair<int, int>>& pins) {
  TerminalMatching result;
  Search search(options, source, target, pins);
  search.run();
  log_verbose("skelmatch: search: " + std::to_string(search.expansions()) + " expansions, " +
              std::to_string(search.electors().size()) + " electors");
  if (!search.complete())
    log_warning("skelmatch: search budget of " + std::to_string(options.search_budget) +
                " expansions exhausted; using the best candidates found");
  std::vector<double> share;
  std::vector<int> assign = search.vote(&share);
  Terms terms = search.evaluate(assign);
  bool fallback = false;
  if (!search.electors().empty() &&
      terms.total() > search.electors().front().cost + options.elector_window) {
    // The vote mixed incompatible candidates: keep the best elector instead.
    assign = search.electors().front().assign;
    terms = search.evaluate(assign);
    fallback = true;
    for (size_t i = 0; i < search.nfs(); ++i) share[i] = search.pair_share(i, assign[i]);
  }
  for (size_t i = 0; i < search.nfs(); ++i) {
    if (assign[i] < 0) continue;
    FeaturePair p;
    p.source = search.source_node(i);
    p.target = search.target_node(static_cast<size_t>(assign[i]));
    p.confidence = std::clamp(share[i], 0.0, 1.0);
    p.origin = "auto";
    p.kind = "terminal";
    result.pairs.push_back(p);
  }
  std::stable_sort(result.pairs.begin(), result.pairs.end(),
                   [](const FeaturePair& a, const FeaturePair& b) { return a.source < b.source; });
  json score = terms_json(terms);
  json diag = search.diagnostics(assign, share);
  score["terminal_pairs"] = diag["pairs"];
  score["geodesic_error_mean"] = diag["geodesic_error_mean"];
  score["orientation_agreement"] = diag["orientation_agreement"];
  score["best_elector_cost"] = search.electors().empty() ? 0.0 : search.electors().front().cost;
  score["electors"] = search.electors().size();
  score["search_expansions"] = search.expansions();
  score["search_complete"] = search.complete();
  score["vote_fallback_to_best"] = fallback;
  score["descriptors"] = search.descriptors();
  result.score = score;
  return result;
}

}  // namespace xparam::skelmatch
