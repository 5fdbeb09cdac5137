// Tests of the level-set (geodesic Reeb graph) skeleton: topology on synthetic shapes with known
// skeletons, the invariants of the RawSkeleton it returns, determinism, input checks, and the
// fast-marching distance it is built on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/errors.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/synthetic_shapes.h"
#include "stages/skeletonize/levelset_skeleton.h"
#include "test_support.h"

using namespace xparam;
using xparam::testing::icosphere;

namespace {

/// Adjacency of a raw skeleton.
std::vector<std::vector<int>> adjacency(const RawSkeleton& sk) {
  std::vector<std::vector<int>> adj(sk.node_positions.size());
  for (const auto& e : sk.edges) {
    adj[static_cast<size_t>(e[0])].push_back(e[1]);
    adj[static_cast<size_t>(e[1])].push_back(e[0]);
  }
  return adj;
}

int count_degree(const RawSkeleton& sk, int degree) {
  int n = 0;
  for (const auto& a : adjacency(sk)) n += static_cast<int>(a.size()) == degree;
  return n;
}

/// Connected and E = N - 1.
bool is_tree(const RawSkeleton& sk) {
  const size_t n = sk.node_positions.size();
  if (sk.edges.size() + 1 != n) return false;
  const auto adj = adjacency(sk);
  std::vector<char> seen(n, 0);
  std::vector<int> stack{0};
  seen[0] = 1;
  size_t count = 1;
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    for (int w : adj[static_cast<size_t>(v)])
      if (!seen[static_cast<size_t>(w)]) {
        seen[static_cast<size_t>(w)] = 1;
        ++count;
        stack.push_back(w);
      }
  }
  return count == n;
}

/// The skeleton as a graph with per-node radius (mean distance to its surface vertices), to
/// count terminals after dropping short branches and to compare topologies.
struct Graph {
  std::vector<Eigen::Vector3d> pos;
  std::vector<double> radius;
  std::vector<std::set<int>> adj;
  std::vector<char> alive;
  int degree(int i) const { return static_cast<int>(adj[static_cast<size_t>(i)].size()); }
};

Graph make_graph(const Mesh& mesh, const RawSkeleton& sk) {
  Graph g;
  const size_t n = sk.node_positions.size();
  g.pos = sk.node_positions;
  g.radius.assign(n, 0.0);
  g.adj.resize(n);
  g.alive.assign(n, 1);
  std::vector<int> count(n, 0);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const size_t k = static_cast<size_t>(sk.vertex_node[static_cast<size_t>(v)]);
    g.radius[k] += (mesh.V.row(v).transpose() - g.pos[k]).norm();
    ++count[k];
  }
  for (size_t k = 0; k < n; ++k) g.radius[k] /= std::max(1, count[k]);
  for (const auto& e : sk.edges) {
    g.adj[static_cast<size_t>(e[0])].insert(e[1]);
    g.adj[static_cast<size_t>(e[1])].insert(e[0]);
  }
  return g;
}

/// Walks from terminal t to the first node of degree != 2; returns that node, the path and its
/// polyline length.
int walk_branch(const Graph& g, int t, std::vector<int>* path, double* length) {
  path->assign(1, t);
  *length = 0;
  int prev = t, cur = *g.adj[static_cast<size_t>(t)].begin();
  *length += (g.pos[static_cast<size_t>(t)] - g.pos[static_cast<size_t>(cur)]).norm();
  while (g.degree(cur) == 2) {
    path->push_back(cur);
    int next = -1;
    for (int x : g.adj[static_cast<size_t>(cur)])
      if (x != prev) next = x;
    *length += (g.pos[static_cast<size_t>(cur)] - g.pos[static_cast<size_t>(next)]).norm();
    prev = cur;
    cur = next;
  }
  return cur;
}

/// Repeatedly removes the shortest terminal branch shorter than `ratio` times the radius of the
/// junction it hangs from (the rule finalize_skeleton applies, with a margin in the tests).
void drop_short_branches(Graph& g, double ratio) {
  for (;;) {
    double best = 0;
    std::vector<int> best_path;
    for (size_t i = 0; i < g.pos.size(); ++i) {
      if (!g.alive[i] || g.degree(static_cast<int>(i)) != 1) continue;
      std::vector<int> path;
      double len = 0;
      const int end = walk_branch(g, static_cast<int>(i), &path, &len);
      if (g.degree(end) < 3) continue;
      if (len < ratio * g.radius[static_cast<size_t>(end)] && (best_path.empty() || len < best)) {
        best = len;
        best_path = path;
      }
    }
    if (best_path.empty()) return;
    for (int n : best_path) {
      for (int x : g.adj[static_cast<size_t>(n)]) g.adj[static_cast<size_t>(x)].erase(n);
      g.adj[static_cast<size_t>(n)].clear();
      g.alive[static_cast<size_t>(n)] = 0;
    }
  }
}

int terminals(const Graph& g) {
  int n = 0;
  for (size_t i = 0; i < g.pos.size(); ++i) n += g.alive[i] && g.degree(static_cast<int>(i)) == 1;
  return n;
}

/// Canonical string of the tree of terminals and junctions (degree-2 chains contracted,
/// junctions closer than their mean radius merged), rooted at its centre: equal strings mean
/// the same topology.
std::string topology(const Graph& g) {
  std::vector<int> feat;
  for (size_t i = 0; i < g.pos.size(); ++i)
    if (g.alive[i] && g.degree(static_cast<int>(i)) != 2) feat.push_back(static_cast<int>(i));
  std::map<int, int> parent;
  for (int f : feat) parent[f] = f;
  std::function<int(int)> find = [&](int x) {
    return parent[x] == x ? x : parent[x] = find(parent[x]);
  };
  std::vector<std::array<int, 2>> links;
  for (int f : feat)
    for (int n0 : g.adj[static_cast<size_t>(f)]) {
      int prev = f, cur = n0;
      double len = (g.pos[static_cast<size_t>(f)] - g.pos[static_cast<size_t>(n0)]).norm();
      while (g.degree(cur) == 2) {
        int next = -1;
        for (int x : g.adj[static_cast<size_t>(cur)])
          if (x != prev) next = x;
        len += (g.pos[static_cast<size_t>(cur)] - g.pos[static_cast<size_t>(next)]).norm();
        prev = cur;
        cur = next;
      }
      if (f < cur) links.push_back({f, cur});
      if (g.degree(f) >= 3 && g.degree(cur) >= 3 &&
          len < 0.5 * (g.radius[static_cast<size_t>(f)] + g.radius[static_cast<size_t>(cur)]))
        parent[find(f)] = find(cur);
    }
  std::map<int, std::vector<int>> radj;
  std::vector<int> nodes;
  for (int f : feat)
    if (find(f) == f) nodes.push_back(f);
  for (const auto& l : links) {
    const int a = find(l[0]), b = find(l[1]);
    if (a == b) continue;
    radj[a].push_back(b);
    radj[b].push_back(a);
  }
  if (nodes.size() <= 1) return "()";
  // Peel leaves to find the centre (one node or two adjacent ones).
  std::map<int, int> deg;
  for (int v : nodes) deg[v] = static_cast<int>(radj[v].size());
  std::set<int> removed;
  std::vector<int> layer;
  for (int v : nodes)
    if (deg[v] <= 1) layer.push_back(v);
  size_t remaining = nodes.size();
  while (remaining > 2) {
    std::vector<int> next;
    for (int v : layer) {
      removed.insert(v);
      --remaining;
      for (int w : radj[v])
        if (!removed.count(w) && --deg[w] == 1) next.push_back(w);
    }
    layer = next;
  }
  std::vector<int> centre;
  for (int v : nodes)
    if (!removed.count(v)) centre.push_back(v);
  std::function<std::string(int, int)> encode = [&](int v, int p) {
    std::vector<std::string> children;
    for (int w : radj[v])
      if (w != p) children.push_back(encode(w, v));
    std::sort(children.begin(), children.end());
    std::string s = "(";
    for (const auto& c : children) s += c;
    return s + ")";
  };
  if (centre.size() == 1) return encode(centre[0], -1);
  std::string a = encode(centre[0], centre[1]), b = encode(centre[1], centre[0]);
  if (b < a) std::swap(a, b);
  return "[" + a + b + "]";
}

/// Every vertex mapped to a valid node, every node owns a vertex, and each node's vertex set
/// is connected through mesh edges inside the set.
void expect_valid_mapping(const Mesh& mesh, const RawSkeleton& sk, const std::string& what) {
  const int n = static_cast<int>(sk.node_positions.size());
  ASSERT_EQ(sk.vertex_node.size(), static_cast<size_t>(mesh.num_vertices()))
      << what << ": vertex_node must have one entry per vertex";
  std::vector<int> owned(static_cast<size_t>(n), 0);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const int k = sk.vertex_node[static_cast<size_t>(v)];
    ASSERT_TRUE(k >= 0 && k < n) << what << ": vertex " << v << " maps to invalid node " << k;
    ++owned[static_cast<size_t>(k)];
  }
  for (int k = 0; k < n; ++k)
    EXPECT_GT(owned[static_cast<size_t>(k)], 0) << what << ": node " << k << " owns no vertex";
  for (const auto& p : sk.node_positions)
    EXPECT_TRUE(p.allFinite()) << what << ": non-finite node position";
  for (const auto& e : sk.edges) {
    EXPECT_NE(e[0], e[1]) << what << ": self loop";
    EXPECT_TRUE(e[0] >= 0 && e[0] < n && e[1] >= 0 && e[1] < n) << what << ": edge out of range";
  }
  // Connectivity of each node's vertex set.
  std::vector<std::vector<int>> nb(static_cast<size_t>(mesh.num_vertices()));
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      nb[static_cast<size_t>(mesh.F(f, c))].push_back(mesh.F(f, (c + 1) % 3));
      nb[static_cast<size_t>(mesh.F(f, (c + 1) % 3))].push_back(mesh.F(f, c));
    }
  std::vector<int> clusters(static_cast<size_t>(n), 0);
  std::vector<char> seen(static_cast<size_t>(mesh.num_vertices()), 0);
  for (int s = 0; s < mesh.num_vertices(); ++s) {
    if (seen[static_cast<size_t>(s)]) continue;
    const int k = sk.vertex_node[static_cast<size_t>(s)];
    ++clusters[static_cast<size_t>(k)];
    std::vector<int> stack{s};
    seen[static_cast<size_t>(s)] = 1;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (int w : nb[static_cast<size_t>(v)])
        if (!seen[static_cast<size_t>(w)] && sk.vertex_node[static_cast<size_t>(w)] == k) {
          seen[static_cast<size_t>(w)] = 1;
          stack.push_back(w);
        }
    }
  }
  int bad = 0;
  for (int k = 0; k < n; ++k) bad += clusters[static_cast<size_t>(k)] > 1;
  EXPECT_EQ(bad, 0) << what << ": " << bad << " nodes have a vertex set that is not connected";
}

const SyntheticShape& quadruped() {
  static const SyntheticShape shape = make_quadruped(QuadrupedOptions());
  return shape;
}


/// A torus (genus 1), major radius R along the XY plane, minor radius r.
Mesh torus(int nu, int nv, double R, double r) {
  Mesh m;
  m.V.resize(nu * nv, 3);
  m.F.resize(2 * nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, w = 2 * M_PI * j / nv;
      m.V.row(i * nv + j) << (R + r * std::cos(w)) * std::cos(u),
          (R + r * std::cos(w)) * std::sin(u), r * std::sin(w);
    }
  int k = 0;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const int a = i * nv + j, b = ((i + 1) % nu) * nv + j, c = ((i + 1) % nu) * nv + (j + 1) % nv,
                d = i * nv + (j + 1) % nv;
      m.F.row(k++) << a, b, c;
      m.F.row(k++) << a, c, d;
    }
  return m;
}

}  // namespace

TEST(LevelSetSkeleton, CapsuleIsAPath) {
  const SyntheticShape cap = make_capsule();
  for (const std::string source : {"longest_limb", "farthest", "centre"}) {
    LevelSetSkeletonOptions o;
    o.source = source;
    const RawSkeleton sk = compute_levelset_skeleton(cap.mesh, o);
    EXPECT_TRUE(is_tree(sk)) << source << ": the capsule's skeleton is not a tree";
    EXPECT_EQ(count_degree(sk, 1), 2) << source << ": a capsule has 2 terminals";
    for (int d = 3; d < 8; ++d)
      EXPECT_EQ(count_degree(sk, d), 0) << source << ": a capsule has no junction";
    EXPECT_GE(sk.node_positions.size(), 10u) << source << ": too few levels along the capsule";
    expect_valid_mapping(cap.mesh, sk, "capsule/" + source);
  }
}

TEST(LevelSetSkeleton, StarHasOneTerminalPerArm) {
  for (int arms = 2; arms <= 6; ++arms) {
    for (bool planar : {true, false}) {
      if (!planar && arms < 4) continue;
      StarOptions so;
      so.arms = arms;
      so.planar = planar;
      const SyntheticShape star = make_star(so);
      const std::string what = "star " + std::to_string(arms) + (planar ? " planar" : " spherical");
      const RawSkeleton sk = compute_levelset_skeleton(star.mesh, LevelSetSkeletonOptions());
      EXPECT_TRUE(is_tree(sk)) << what << ": not a tree";
      EXPECT_GE(count_degree(sk, 1), arms) << what << ": fewer raw terminals than arms";
      Graph g = make_graph(star.mesh, sk);
      drop_short_branches(g, 1.5);
      EXPECT_EQ(terminals(g), arms) << what << ": terminals after dropping short branches";
      // Every arm's tip has a terminal close to it (the terminal node is the centroid of the
      // cap region at the tip, so within about a radius of the cap centre).
      for (size_t l = 0; l < star.tips.size(); ++l) {
        double best = 1e300;
        for (size_t i = 0; i < g.pos.size(); ++i)
          if (g.alive[i] && g.degree(static_cast<int>(i)) == 1)
            best = std::min(best, (g.pos[i] - star.tips[l]).norm());
        EXPECT_LT(best, 2 * so.arm_radius)
            << what << ": no terminal near the tip of " << star.tip_names[l];
      }
      expect_valid_mapping(star.mesh, sk, what);
    }
  }
}

TEST(LevelSetSkeleton, QuadrupedHasSixTerminals) {
  const SyntheticShape& q = quadruped();
  const RawSkeleton sk = compute_levelset_skeleton(q.mesh, LevelSetSkeletonOptions());
  EXPECT_TRUE(is_tree(sk)) << "the quadruped's skeleton is not a tree";
  Graph g = make_graph(q.mesh, sk);
  drop_short_branches(g, 1.5);
  EXPECT_EQ(terminals(g), kQuadrupedLimbs) << "head, tail and four feet";
  const QuadrupedOptions qo;
  for (size_t l = 0; l < q.tips.size(); ++l) {
    double best = 1e300;
    for (size_t i = 0; i < g.pos.size(); ++i)
      if (g.alive[i] && g.degree(static_cast<int>(i)) == 1)
        best = std::min(best, (g.pos[i] - q.tips[l]).norm());
    EXPECT_LT(best, 0.25) << "no terminal near the quadruped's " << q.tip_names[l];
  }
  expect_valid_mapping(q.mesh, sk, "quadruped");
}

TEST(LevelSetSkeleton, PosedQuadrupedHasTheSameTopology) {
  const SyntheticShape& rest = quadruped();
  QuadrupedPose pose;
  pose.leg_swing = {0.5, -0.4, -0.3, 0.6};
  pose.neck_angle = 1.0;
  pose.tail_angle = -0.2;
  const SyntheticShape posed = pose_quadruped(rest, QuadrupedOptions(), pose);
  const LevelSetSkeletonOptions o;
  LevelSetSkeletonStats s0, s1;
  const RawSkeleton a = compute_levelset_skeleton(rest.mesh, o, &s0);
  const RawSkeleton b = compute_levelset_skeleton(posed.mesh, o, &s1);
  Graph ga = make_graph(rest.mesh, a), gb = make_graph(posed.mesh, b);
  drop_short_branches(ga, 1.5);
  drop_short_branches(gb, 1.5);
  EXPECT_EQ(terminals(ga), terminals(gb)) << "the two poses have different terminal counts";
  EXPECT_EQ(topology(ga), topology(gb)) << "the two poses have different skeleton topologies";
  EXPECT_EQ(rest.vertex_limb[static_cast<size_t>(s0.source_vertex)],
            posed.vertex_limb[static_cast<size_t>(s1.source_vertex)])
      << "the source is not on the same limb in both poses";
  expect_valid_mapping(posed.mesh, b, "posed quadruped");
}

TEST(LevelSetSkeleton, SimilarityAndPermutationKeepTheTopology) {
  ShapeTransform t;
  t.rotation = random_rotation(7);
  t.translation = Eigen::Vector3d(3, -1, 2);
  t.scale = 2.5;
  t.permute = true;
  t.seed = 11;
  const TransformedShape moved = transform_shape(quadruped(), t);
  const RawSkeleton a = compute_levelset_skeleton(quadruped().mesh, LevelSetSkeletonOptions());
  const RawSkeleton b = compute_levelset_skeleton(moved.shape.mesh, LevelSetSkeletonOptions());
  Graph ga = make_graph(quadruped().mesh, a), gb = make_graph(moved.shape.mesh, b);
  drop_short_branches(ga, 1.5);
  drop_short_branches(gb, 1.5);
  EXPECT_EQ(terminals(ga), terminals(gb)) << "a similarity transform changed the terminal count";
  EXPECT_EQ(topology(ga), topology(gb)) << "a similarity transform changed the topology";
  expect_valid_mapping(moved.shape.mesh, b, "transformed quadruped");
}

TEST(LevelSetSkeleton, TreeAndValidMappingForEverySourceAndWidth) {
  const SyntheticShape& q = quadruped();
  for (const std::string source : {"longest_limb", "farthest", "centre"})
    for (double width : {0.004, 0.02, 0.08}) {
      LevelSetSkeletonOptions o;
      o.source = source;
      o.band_width = width;
      o.min_band_edges = 0;  // allow levels thinner than the faces
      LevelSetSkeletonStats st;
      const RawSkeleton sk = compute_levelset_skeleton(q.mesh, o, &st);
      const std::string what = source + " width " + std::to_string(width);
      EXPECT_TRUE(is_tree(sk)) << what << ": not a tree (" << sk.node_positions.size() << " nodes, "
                               << sk.edges.size() << " edges)";
      EXPECT_EQ(st.genus, 0) << what;
      EXPECT_EQ(st.cycles, 0) << what;
      EXPECT_GT(st.levels, 1) << what;
      expect_valid_mapping(q.mesh, sk, what);
    }
}

TEST(LevelSetSkeleton, Deterministic) {
  const SyntheticShape& q = quadruped();
  for (const std::string source : {"longest_limb", "centre"}) {
    LevelSetSkeletonOptions o;
    o.source = source;
    const RawSkeleton a = compute_levelset_skeleton(q.mesh, o);
    const RawSkeleton b = compute_levelset_skeleton(q.mesh, o);
    ASSERT_EQ(a.node_positions.size(), b.node_positions.size()) << source << ": node counts differ";
    for (size_t i = 0; i < a.node_positions.size(); ++i)
      EXPECT_EQ(a.node_positions[i], b.node_positions[i]) << source << ": node " << i << " moved";
    EXPECT_EQ(a.edges, b.edges) << source << ": edges differ between runs";
    EXPECT_EQ(a.vertex_node, b.vertex_node) << source << ": vertex_node differs between runs";
  }
}

TEST(LevelSetSkeleton, ExplicitSourceIsATerminal) {
  const SyntheticShape cap = make_capsule();
  LevelSetSkeletonOptions o;
  o.source_vertex = cap.tip_vertex[0];
  LevelSetSkeletonStats st;
  const RawSkeleton sk = compute_levelset_skeleton(cap.mesh, o, &st);
  EXPECT_EQ(st.source_vertex, cap.tip_vertex[0]) << "source_vertex was not used";
  const auto adj = adjacency(sk);
  EXPECT_EQ(adj[static_cast<size_t>(sk.vertex_node[static_cast<size_t>(o.source_vertex)])].size(),
            1u)
      << "the source's node is not a terminal";
  EXPECT_EQ(sk.vertex_node[static_cast<size_t>(o.source_vertex)], 0)
      << "nodes are numbered from the source";
}

TEST(LevelSetSkeleton, TorusKeepsItsLoop) {
  const Mesh t = torus(64, 24, 1.0, 0.3);
  LevelSetSkeletonStats st;
  const RawSkeleton sk = compute_levelset_skeleton(t, LevelSetSkeletonOptions(), &st);
  EXPECT_EQ(st.genus, 1) << "genus from the Euler characteristic";
  EXPECT_EQ(st.cycles, 1) << "the Reeb graph of a torus has one loop";
  // min - saddle = loop = saddle - max: the source and the farthest point are the terminals.
  EXPECT_EQ(count_degree(sk, 1), 2) << "a torus has two terminals (source and farthest point)";
  expect_valid_mapping(t, sk, "torus");
}

TEST(LevelSetSkeleton, FastMarchingDistances) {
  // Planar grid: unfolding is exact.
  const int n = 30;
  Mesh grid;
  grid.V.resize(n * n, 3);
  grid.F.resize(2 * (n - 1) * (n - 1), 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) grid.V.row(i * n + j) << i / double(n - 1), j / double(n - 1), 0;
  int k = 0;
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j) {
      const int a = i * n + j;
      grid.F.row(k++) << a, a + n, a + n + 1;
      grid.F.row(k++) << a, a + n + 1, a + 1;
    }
  for (int src : {0, n - 1, n * n / 2 + n / 2}) {
    const Eigen::VectorXd d = levelset_geodesic_distance(grid, src);
    double err = 0;
    for (int v = 0; v < n * n; ++v)
      err = std::max(err, std::abs(d(v) - (grid.V.row(v) - grid.V.row(src)).norm()));
    EXPECT_LT(err, 1e-9) << "planar fast marching from vertex " << src << " is not exact";
  }
  // Unit sphere: distance from a vertex is the angle; within 1.5 % of it away from the source.
  const Mesh s = icosphere(4);
  const Eigen::VectorXd d = levelset_geodesic_distance(s, 0);
  const Eigen::Vector3d p0 = s.V.row(0).transpose();
  double worst = 0;
  for (int v = 0; v < s.num_vertices(); ++v) {
    const double exact = std::acos(std::clamp(p0.dot(s.V.row(v).transpose()), -1.0, 1.0));
    if (exact > 0.3) worst = std::max(worst, std::abs(d(v) - exact) / exact);
    EXPECT_GE(d(v), 0) << "negative distance at vertex " << v;
  }
  EXPECT_LT(worst, 0.015) << "fast marching on the sphere: worst relative error " << worst;
  EXPECT_THROW(levelset_geodesic_distance(s, -1), InvalidInputError)
      << "source out of range accepted";
}

TEST(LevelSetSkeleton, RejectsBadInput) {
  const Mesh cube = xparam::testing::unit_cube();
  auto expect_invalid = [&](const Mesh& m, const LevelSetSkeletonOptions& o,
                            const std::string& needle) {
    try {
      compute_levelset_skeleton(m, o);
      FAIL() << "accepted input that should fail with '" << needle << "'";
    } catch (const InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
          << "message lacks '" << needle << "': " << e.what();
    }
  };
  LevelSetSkeletonOptions o;
  o.source = "middle";
  expect_invalid(cube, o, "source must be");
  o = LevelSetSkeletonOptions();
  o.band_width = -1;
  expect_invalid(cube, o, "band_width");
  o = LevelSetSkeletonOptions();
  o.band_width = 0;
  o.min_band_edges = 0;
  expect_invalid(cube, o, "both 0");
  o = LevelSetSkeletonOptions();
  o.source_vertex = 8;
  expect_invalid(cube, o, "out of range");
  expect_invalid(Mesh(), LevelSetSkeletonOptions(), "empty mesh");
  Mesh extra = cube;
  extra.V.conservativeResize(9, 3);
  extra.V.row(8) << 5, 5, 5;
  expect_invalid(extra, LevelSetSkeletonOptions(), "in no face");
  Mesh two = cube;
  two.V.conservativeResize(16, 3);
  two.F.conservativeResize(24, 3);
  two.V.bottomRows(8) = cube.V.rowwise() + Eigen::RowVector3d(3, 0, 0);
  two.F.bottomRows(12) = cube.F.array() + 8;
  expect_invalid(two, LevelSetSkeletonOptions(), "several connected components");
}

TEST(LevelSetSkeleton, RealMeshes) {
  // Informational (printed), with the invariants asserted; skipped when the data is absent.
  const std::vector<std::string> names = {"triceratops.off", "diplodocus.off", "cow.off",
                                          "homer.off", "man.off"};
  std::vector<std::string> paths;
  for (const auto& n : names)
    if (!xparam::testing::example_mesh(n).empty())
      paths.push_back(xparam::testing::example_mesh(n));
  for (const char* n :
       {"tosca/wolf0.off", "tosca/wolf1.off", "tosca/horse0.off", "tosca/horse5.off"})
    if (!xparam::testing::shared_data(n).empty()) paths.push_back(xparam::testing::shared_data(n));
  if (paths.empty()) GTEST_SKIP() << "no example or shared data (run scripts/fetch-examples.sh)";
  for (const auto& path : paths) {
    const LoadedMesh lm = load_mesh(path);
    LevelSetSkeletonStats st;
    Stopwatch sw;
    const RawSkeleton sk = compute_levelset_skeleton(lm.mesh, LevelSetSkeletonOptions(), &st);
    const double seconds = sw.seconds();
    EXPECT_TRUE(is_tree(sk)) << path << ": not a tree";
    expect_valid_mapping(lm.mesh, sk, path);
    EXPECT_LT(seconds, 5.0) << path << ": far too slow";
    Graph g = make_graph(lm.mesh, sk);
    const int raw = terminals(g);
    drop_short_branches(g, 1.0);
    std::printf(
        "%-60s V=%6d %.3f s  source %d  levels %d  nodes %zu  terminals raw %d, after "
        "dropping branches < 1 radius %d\n",
        path.c_str(), lm.mesh.num_vertices(), seconds, st.source_vertex, st.levels,
        sk.node_positions.size(), raw, terminals(g));
  }
}
