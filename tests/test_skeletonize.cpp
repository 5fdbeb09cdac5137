// Tests of stage 1 (xparam-skeletonize): the cotangent Laplacian, the MCF skeleton and its
// post-processing, on synthetic shapes with known topology, on the small examples, and the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "common/cotangent_laplacian.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/mesh_io.h"
#include "common/skeleton.h"
#include "common/synthetic_shapes.h"
#include "stages/skeletonize/finalize_skeleton.h"
#include "stages/skeletonize/mcf_skeleton.h"
#include "stages/skeletonize/skeletonize.h"
#include "test_support.h"

using namespace xparam;
using xparam::testing::example_mesh;
using xparam::testing::run_command;
using xparam::testing::shared_data;
using xparam::testing::stage_binary;
using xparam::testing::temp_dir;
using xparam::testing::write_text;

namespace {

// Generalized winding number of the closed mesh around p (1 inside, 0 outside), by summing the
// signed solid angles of the triangles (Van Oosterom & Strackee). Independent of the BVH ray
// parity used by the implementation.
double winding_number(const Mesh& m, const Eigen::Vector3d& p) {
  double sum = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)).transpose() - p;
    const Eigen::Vector3d b = m.V.row(m.F(f, 1)).transpose() - p;
    const Eigen::Vector3d c = m.V.row(m.F(f, 2)).transpose() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    sum += 2.0 * std::atan2(num, den);
  }
  return sum / (4.0 * M_PI);
}

// Every invariant of a finished skeleton on `mesh`; `name` prefixes the messages.
void check_invariants(const Mesh& mesh, const Skeleton& s, const std::string& name,
                      bool check_inside = true, int genus = 0) {
  const int nv = mesh.num_vertices();
  const int nn = static_cast<int>(s.nodes.size());
  ASSERT_GT(nn, 0) << name << ": no nodes";
  EXPECT_EQ(s.mesh_vertices, nv) << name << ": mesh_vertices";
  EXPECT_EQ(s.mesh_faces, mesh.num_faces()) << name << ": mesh_faces";
  ASSERT_EQ(static_cast<int>(s.vertex_node.size()), nv) << name << ": vertex_node size";
  ASSERT_EQ(static_cast<int>(s.vertex_branch.size()), nv) << name << ": vertex_branch size";
  ASSERT_EQ(static_cast<int>(s.vertex_coord.size()), nv) << name << ": vertex_coord size";
  // A tree for genus 0, one independent cycle per handle otherwise; connected.
  EXPECT_EQ(static_cast<int>(s.edges.size()), nn - 1 + genus)
      << name << ": expected E = N - 1 + genus (" << genus << ")";
  {
    std::vector<std::vector<int>> adj(static_cast<size_t>(nn));
    for (const auto& e : s.edges) {
      adj[static_cast<size_t>(e[0])].push_back(e[1]);
      adj[static_cast<size_t>(e[1])].push_back(e[0]);
    }
    std::vector<char> seen(static_cast<size_t>(nn), 0);
    std::vector<int> stack{0};
    seen[0] = 1;
    int count = 0;
    while (!stack.empty()) {
      int u = stack.back();
      stack.pop_back();
      ++count;
      for (int w : adj[static_cast<size_t>(u)])
        if (!seen[static_cast<size_t>(w)]) {
          seen[static_cast<size_t>(w)] = 1;
          stack.push_back(w);
        }
    }
    EXPECT_EQ(count, nn) << name << ": skeleton graph is not connected";
  }
  // Node vertex lists partition the vertices consistently with vertex_node.
  std::vector<int> owner(static_cast<size_t>(nv), -1);
  for (const auto& n : s.nodes) {
    EXPECT_FALSE(n.vertices.empty()) << name << ": node " << n.id << " owns no vertex";
    EXPECT_TRUE(std::is_sorted(n.vertices.begin(), n.vertices.end()))
        << name << ": node " << n.id << " vertices not sorted";
    EXPECT_TRUE(n.position.allFinite()) << name << ": node " << n.id << " position";
    EXPECT_TRUE(std::isfinite(n.radius) && n.radius > 0) << name << ": node " << n.id << " radius";
    for (int v : n.vertices) {
      ASSERT_TRUE(v >= 0 && v < nv) << name << ": node " << n.id << " vertex out of range";
      EXPECT_EQ(owner[static_cast<size_t>(v)], -1) << name << ": vertex " << v << " in two nodes";
      owner[static_cast<size_t>(v)] = n.id;
    }
  }
  int unmapped = 0, bad_coord = 0, bad_branch = 0;
  for (int i = 0; i < nv; ++i) {
    const int n = s.vertex_node[static_cast<size_t>(i)];
    if (n < 0 || n >= nn || owner[static_cast<size_t>(i)] != n) ++unmapped;
    const SkeletonCoordinate& c = s.vertex_coord[static_cast<size_t>(i)];
    if (c.branch < 0 || c.branch >= static_cast<int>(s.branches.size()) ||
        c.branch != s.vertex_branch[static_cast<size_t>(i)]) {
      ++bad_branch;
      continue;
    }
    const SkeletonBranch& b = s.branches[static_cast<size_t>(c.branch)];
    if (!std::isfinite(c.t) || c.t < 0 || c.t > b.length + 1e-12 || !c.point.allFinite() ||
        (c.point - s.point_at(c.branch, c.t)).norm() > 1e-9 * (1 + b.length))
      ++bad_coord;
    if (std::find(b.nodes.begin(), b.nodes.end(), n) == b.nodes.end()) ++bad_branch;
  }
  EXPECT_EQ(unmapped, 0) << name << ": vertices without a consistent node";
  EXPECT_EQ(bad_coord, 0) << name << ": vertices with a bad continuous coordinate";
  EXPECT_EQ(bad_branch, 0) << name << ": vertices whose branch does not contain their node";
  // Each branch's vertex set is one edge-connected region.
  {
    std::vector<std::vector<int>> adj(static_cast<size_t>(nv));
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        adj[static_cast<size_t>(mesh.F(f, k))].push_back(mesh.F(f, (k + 1) % 3));
        adj[static_cast<size_t>(mesh.F(f, (k + 1) % 3))].push_back(mesh.F(f, k));
      }
    std::vector<int> pieces(s.branches.size(), 0);
    std::vector<char> seen(static_cast<size_t>(nv), 0);
    for (int v = 0; v < nv; ++v) {
      if (seen[static_cast<size_t>(v)]) continue;
      const int b = s.vertex_branch[static_cast<size_t>(v)];
      ++pieces[static_cast<size_t>(b)];
      std::vector<int> stack{v};
      seen[static_cast<size_t>(v)] = 1;
      while (!stack.empty()) {
        int u = stack.back();
        stack.pop_back();
        for (int w : adj[static_cast<size_t>(u)])
          if (!seen[static_cast<size_t>(w)] && s.vertex_branch[static_cast<size_t>(w)] == b) {
            seen[static_cast<size_t>(w)] = 1;
            stack.push_back(w);
          }
      }
    }
    for (size_t b = 0; b < pieces.size(); ++b)
      EXPECT_LE(pieces[b], 1) << name << ": branch " << b << " region has " << pieces[b]
                              << " connected pieces";
  }
  if (check_inside) {
    int outside = 0;
    for (const auto& n : s.nodes)
      if (winding_number(mesh, n.position) < 0.5) ++outside;
    EXPECT_EQ(outside, 0) << name << ": " << outside << " of " << nn
                          << " nodes are outside the surface (winding number < 1/2)";
  }
  EXPECT_GT(s.D, 0) << name << ": D";
}

// The terminal nearest to p and its distance.
double nearest_terminal_distance(const Skeleton& s, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (int t : s.terminals)
    best = std::min(best, (s.nodes[static_cast<size_t>(t)].position - p).norm());
  return best;
}

const SyntheticShape& capsule() {
  static const SyntheticShape shape = make_capsule(CapsuleOptions());
  return shape;
}

// A torus around Z (major radius R, minor r), nu x nv quads split into triangles, outward.
Mesh make_torus(double R, double r, int nu, int nv) {
  Mesh m;
  m.V.resize(nu * nv, 3);
  m.F.resize(2 * nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      m.V.row(i * nv + j) << (R + r * std::cos(v)) * std::cos(u),
          (R + r * std::cos(v)) * std::sin(u), r * std::sin(v);
    }
  auto id = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
  int f = 0;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      m.F.row(f++) << id(i, j), id(i + 1, j), id(i + 1, j + 1);
      m.F.row(f++) << id(i, j), id(i + 1, j + 1), id(i, j + 1);
    }
  return m;
}

std::string off_text(const Mesh& m) {
  std::ostringstream os;
  os << std::setprecision(17) << "OFF\n" << m.num_vertices() << " " << m.num_faces() << " 0\n";
  for (int i = 0; i < m.num_vertices(); ++i)
    os << m.V(i, 0) << " " << m.V(i, 1) << " " << m.V(i, 2) << "\n";
  for (int f = 0; f < m.num_faces(); ++f)
    os << "3 " << m.F(f, 0) << " " << m.F(f, 1) << " " << m.F(f, 2) << "\n";
  return os.str();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
TEST(CotangentLaplacian, SymmetricZeroRowSumsAndAreas) {
  const Mesh& m = capsule().mesh;
  const Eigen::SparseMatrix<double> L = cotangent_laplacian(m.V, m.F);
  EXPECT_EQ(L.rows(), m.num_vertices()) << "Laplacian size";
  const Eigen::SparseMatrix<double> Lt = L.transpose();
  EXPECT_LT((L - Lt).norm(), 1e-12 * L.norm()) << "Laplacian is not symmetric";
  const Eigen::VectorXd rows = L * Eigen::VectorXd::Ones(L.cols());
  EXPECT_LT(rows.cwiseAbs().maxCoeff(), 1e-9) << "Laplacian rows do not sum to zero";
  for (int k = 0; k < L.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, k); it; ++it)
      if (it.row() != it.col()) {
        EXPECT_GE(it.value(), 0) << "negative off-diagonal with min_cot 0";
      }
  const Eigen::VectorXd A = mixed_voronoi_areas(m.V, m.F);
  EXPECT_NEAR(A.sum(), surface_area(m), 1e-9 * surface_area(m)) << "mixed areas sum to the area";
  EXPECT_GT(A.minCoeff(), 0) << "every vertex has a positive area";
}

TEST(CotangentLaplacian, DegenerateTrianglesStayFinite) {
  // A triangle with a repeated position and a needle triangle.
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 0, 0, 2, 0, 0, 0.5, 1e-30, 0;
  Eigen::MatrixXi F(3, 3);
  F << 0, 1, 2, 0, 3, 4, 1, 3, 4;
  CotangentOptions o;
  o.max_cot = 1e4;
  const Eigen::MatrixXd C = cotangent_angles(V, F, o);
  EXPECT_TRUE(C.allFinite()) << "cotangents of degenerate triangles must be finite";
  EXPECT_LE(C.maxCoeff(), 1e4) << "cotangents are clamped to max_cot";
  EXPECT_GE(C.minCoeff(), 0) << "cotangents are clamped to min_cot";
  const Eigen::SparseMatrix<double> L = cotangent_laplacian(V, F, o);
  EXPECT_TRUE(Eigen::MatrixXd(L).allFinite()) << "Laplacian of degenerate triangles is finite";
  EXPECT_TRUE(mixed_voronoi_areas(V, F).allFinite()) << "areas of degenerate triangles are finite";
  Eigen::MatrixXd Vnan = V;
  Vnan(0, 0) = std::nan("");
  EXPECT_THROW(cotangent_laplacian(Vnan, F), AlgorithmError) << "non-finite input must throw";
}

// ---------------------------------------------------------------------------------------------
TEST(Skeletonize, CapsuleIsOnePathWithTwoTerminals) {
  const SyntheticShape& shape = capsule();
  const Skeleton s = run_skeletonize(SkeletonizeOptions(), shape.mesh);
  check_invariants(shape.mesh, s, "capsule");
  EXPECT_EQ(s.terminals.size(), 2u) << "capsule: terminals";
  EXPECT_EQ(s.junctions.size(), 0u) << "capsule: junctions";
  EXPECT_EQ(s.branches.size(), 1u) << "capsule: one branch";
  for (size_t l = 0; l < shape.tips.size(); ++l)
    EXPECT_LT(nearest_terminal_distance(s, shape.tips[l]), 0.5)
        << "capsule: no terminal near tip " << shape.tip_names[l];
  // The coordinate runs along the axis: t increases monotonically with x (up to the caps).
  const SkeletonBranch& b = s.branches[0];
  const double sign = s.nodes[static_cast<size_t>(b.nodes.back())].position.x() >
                              s.nodes[static_cast<size_t>(b.nodes.front())].position.x()
                          ? 1.0
                          : -1.0;
  double worst = 0;
  for (int i = 0; i < shape.mesh.num_vertices(); ++i) {
    const double x = shape.mesh.V(i, 0);
    if (std::abs(x) > 0.8) continue;  // away from the caps
    const double expect = sign * (s.vertex_coord[static_cast<size_t>(i)].point.x());
    worst = std::max(worst, std::abs(expect - sign * x));
  }
  EXPECT_LT(worst, 0.1) << "capsule: the skeleton point of a vertex should be level with it";
}

TEST(Skeletonize, StarHasKTerminalsAndOneJunctionRegion) {
  for (int arms : {3, 5}) {
    StarOptions so;
    so.arms = arms;
    const SyntheticShape shape = make_star(so);
    const Skeleton s = run_skeletonize(SkeletonizeOptions(), shape.mesh);
    const std::string name = "star" + std::to_string(arms);
    check_invariants(shape.mesh, s, name);
    EXPECT_EQ(static_cast<int>(s.terminals.size()), arms) << name << ": terminals";
    EXPECT_GE(s.junctions.size(), 1u) << name << ": junctions";
    for (int j : s.junctions)
      EXPECT_LT(s.nodes[static_cast<size_t>(j)].position.norm(), so.hub_radius + so.arm_radius)
          << name << ": junction " << j << " is outside the hub region";
    for (size_t l = 0; l < shape.tips.size(); ++l)
      EXPECT_LT(nearest_terminal_distance(s, shape.tips[l]), 0.35)
          << name << ": no terminal near " << shape.tip_names[l];
  }
}

TEST(Skeletonize, QuadrupedHasSixTerminals) {
  const SyntheticShape shape = make_quadruped(QuadrupedOptions());
  const Skeleton s = run_skeletonize(SkeletonizeOptions(), shape.mesh);
  check_invariants(shape.mesh, s, "quadruped");
  EXPECT_EQ(s.terminals.size(), 6u) << "quadruped: terminals (4 feet, head, tail)";
  for (size_t l = 0; l < shape.tips.size(); ++l)
    EXPECT_LT(nearest_terminal_distance(s, shape.tips[l]), 0.35)
        << "quadruped: no terminal near " << shape.tip_names[l];
}

TEST(Skeletonize, TorusIsOneCycle) {
  const Mesh m = make_torus(1.0, 0.3, 80, 24);
  ASSERT_GT(signed_volume(m), 0) << "torus must be outward oriented";
  const Skeleton s = run_skeletonize(SkeletonizeOptions(), m);
  check_invariants(m, s, "torus", true, 1);
  EXPECT_TRUE(s.terminals.empty()) << "torus: no terminals";
  EXPECT_TRUE(s.junctions.empty()) << "torus: no junctions";
  EXPECT_EQ(s.branches.size(), 1u) << "torus: one cyclic branch";
  for (const auto& n : s.nodes)
    EXPECT_NEAR(n.position.head<2>().norm(), 1.0, 0.1) << "torus: node off the core circle";
}

TEST(Skeletonize, Deterministic) {
  const Mesh& m = capsule().mesh;
  SkeletonizeOptions o;
  const std::string a = format_json(skeleton_to_json(run_skeletonize(o, m)));
  const std::string b = format_json(skeleton_to_json(run_skeletonize(o, m)));
  EXPECT_EQ(a, b) << "two runs on the same mesh gave different documents";
}

TEST(Skeletonize, JsonRoundTripAndSchemaFields) {
  const Mesh& m = capsule().mesh;
  const Skeleton s = run_skeletonize(SkeletonizeOptions(), m);
  const json doc = skeleton_to_json(s);
  const Skeleton r = skeleton_from_json(doc, "capsule.skel.json");
  EXPECT_EQ(r.nodes.size(), s.nodes.size()) << "round trip: nodes";
  EXPECT_EQ(r.branches.size(), s.branches.size()) << "round trip: branches (ids must match)";
  EXPECT_EQ(r.vertex_branch, s.vertex_branch) << "round trip: vertex branches";
  std::ifstream in(std::string(XPARAM_SOURCE_DIR) + "/schemas/skeleton.schema.json");
  ASSERT_TRUE(in.good()) << "schemas/skeleton.schema.json is missing";
  const json schema = json::parse(in);
  for (const auto& field : schema.at("required"))
    EXPECT_TRUE(doc.contains(field.get<std::string>()))
        << "document lacks required field " << field;
  for (const auto& [key, value] : doc.items())
    EXPECT_TRUE(schema.at("properties").contains(key)) << "schema does not describe " << key;
}

TEST(Skeletonize, DegenerateTrianglesGiveNoNaN) {
  // Collapse one edge of the capsule geometrically (two coincident vertices): zero-area faces.
  Mesh m = capsule().mesh;
  const int a = m.F(0, 0), b = m.F(0, 1);
  m.V.row(b) = m.V.row(a);
  try {
    const Skeleton s = run_skeletonize(SkeletonizeOptions(), m);
    for (const auto& n : s.nodes) EXPECT_TRUE(n.position.allFinite()) << "NaN node position";
    for (const auto& c : s.vertex_coord)
      EXPECT_TRUE(std::isfinite(c.t) && c.point.allFinite()) << "NaN vertex coordinate";
    EXPECT_EQ(s.terminals.size(), 2u) << "degenerate capsule: terminals";
  } catch (const AlgorithmError& e) {
    SUCCEED() << "refused with an AlgorithmError: " << e.what();
  }
}

TEST(Finalize, RejectsInconsistentRawSkeleton) {
  const Mesh& m = capsule().mesh;
  RawSkeleton raw;
  raw.node_positions = {Eigen::Vector3d::Zero()};
  raw.vertex_node.assign(static_cast<size_t>(m.num_vertices()) - 1, 0);
  EXPECT_THROW(finalize_skeleton(m, raw), AlgorithmError) << "vertex_node of the wrong size";
  raw.vertex_node.assign(static_cast<size_t>(m.num_vertices()), 1);
  EXPECT_THROW(finalize_skeleton(m, raw), AlgorithmError) << "vertex_node out of range";
}

TEST(Finalize, PrunesShortTerminalBranchesAndEmptyNodes) {
  // A straight raw skeleton along the capsule axis plus a spurious stub at the middle and an
  // empty node; vertices by nearest axis node.
  const Mesh& m = capsule().mesh;
  RawSkeleton raw;
  for (int k = 0; k <= 20; ++k) raw.node_positions.push_back(Eigen::Vector3d(-1.0 + 0.1 * k, 0, 0));
  for (int k = 0; k < 20; ++k) raw.edges.push_back({k, k + 1});
  raw.node_positions.push_back(Eigen::Vector3d(0, 0.05, 0));  // 21: stub, short
  raw.edges.push_back({10, 21});
  raw.node_positions.push_back(Eigen::Vector3d(0.05, 0, 0));  // 22: empty, between 10 and 11
  raw.edges.push_back({10, 22});
  raw.edges.push_back({22, 11});
  raw.edges.erase(std::find(raw.edges.begin(), raw.edges.end(), std::array<int, 2>{10, 11}));
  for (int i = 0; i < m.num_vertices(); ++i) {
    const double x = std::clamp(m.V(i, 0), -1.0, 1.0);
    int k = static_cast<int>(std::lround((x + 1.0) / 0.1));
    raw.vertex_node.push_back(k);
  }
  raw.vertex_node[0] = 21;  // the stub owns one vertex
  FinalizeStats st;
  const Skeleton s = finalize_skeleton(m, raw, FinalizeOptions(), &st);
  check_invariants(m, s, "pruned capsule");
  EXPECT_EQ(s.terminals.size(), 2u) << "the stub should be pruned";
  EXPECT_EQ(s.junctions.size(), 0u) << "no junction after pruning";
  EXPECT_GE(st.pruned_branches, 1) << "pruning count";
  EXPECT_GE(st.removed_empty_nodes, 1) << "the empty node should be removed";
}

TEST(Finalize, StraightensExcursions) {
  // A straight raw skeleton along the capsule axis whose nodes 9..11 ran off along a collapsed
  // sheet (to x = 1.2 near the far cap, inside the capsule) and came back: long steps in and out of the run,
  // brackets 8 and 12 close together. Finalize must put them back on the line 8-12.
  const Mesh& m = capsule().mesh;
  RawSkeleton raw;
  for (int k = 0; k <= 20; ++k) raw.node_positions.push_back(Eigen::Vector3d(-1.0 + 0.1 * k, 0, 0));
  for (int k = 9; k <= 11; ++k) raw.node_positions[static_cast<size_t>(k)] = Eigen::Vector3d(1.2, 0.1, 0.0);
  for (int k = 0; k < 20; ++k) raw.edges.push_back({k, k + 1});
  for (int i = 0; i < m.num_vertices(); ++i) {
    const double x = std::clamp(m.V(i, 0), -1.0, 1.0);
    raw.vertex_node.push_back(static_cast<int>(std::lround((x + 1.0) / 0.1)));
  }
  FinalizeStats st;
  const Skeleton s = finalize_skeleton(m, raw, FinalizeOptions(), &st);
  check_invariants(m, s, "capsule with an excursion");
  EXPECT_EQ(st.excursion_nodes, 3) << "the three nodes of the excursion should be straightened";
  for (const auto& n : s.nodes)
    EXPECT_LT(std::abs(n.position.y()), 1e-9) << "node " << n.id << " is still off the axis";
  ASSERT_EQ(s.branches.size(), 1u) << "one branch";
  EXPECT_NEAR(s.branches[0].length, 2.0, 1e-9) << "the branch should be the straight axis";
  FinalizeOptions off;
  off.excursion_jump_ratio = 0;
  FinalizeStats st_off;
  const Skeleton s_off = finalize_skeleton(m, raw, off, &st_off);
  EXPECT_EQ(st_off.excursion_nodes, 0) << "excursion_jump_ratio = 0 must turn the step off";
  EXPECT_GT(s_off.branches[0].length, 2.5) << "without the step the excursion stays";
}

// A straight raw skeleton along the capsule axis (nodes 0..20 at x = -1 + 0.1 k) whose
// vertex-to-node record has drifted along the branch: every vertex is owned by its nearest node,
// except those nearest to nodes 6..12 (x in [-0.45, 0.25]), which are owned by the node 0.5
// further toward +X (5 segments, beyond the default projection window of 3). MCF collapses do
// this on real limbs (a TOSCA cat's tail: vertices at its root owned by nodes near its middle,
// 0.2 D away), and the segmentation then cuts the limb at a different depth on each mesh.
RawSkeleton drifted_capsule_record(const Mesh& m) {
  RawSkeleton raw;
  for (int k = 0; k <= 20; ++k) raw.node_positions.push_back(Eigen::Vector3d(-1.0 + 0.1 * k, 0, 0));
  for (int k = 0; k < 20; ++k) raw.edges.push_back({k, k + 1});
  for (int i = 0; i < m.num_vertices(); ++i) {
    const double x = std::clamp(m.V(i, 0), -1.0, 1.0);
    int k = static_cast<int>(std::lround((x + 1.0) / 0.1));
    if (k >= 6 && k <= 12) k += 5;
    raw.vertex_node.push_back(k);
  }
  return raw;
}

// Largest distance along the axis between a vertex's coordinate point and its foot on the axis,
// over the cylinder (|x| <= 0.9; on the caps the coordinate smoothing blends the clamped feet).
double worst_axis_offset(const Mesh& m, const Skeleton& s) {
  double worst = 0;
  for (int i = 0; i < m.num_vertices(); ++i) {
    if (std::abs(m.V(i, 0)) > 0.9) continue;
    worst = std::max(worst, std::abs(s.vertex_coord[static_cast<size_t>(i)].point.x() - m.V(i, 0)));
  }
  return worst;
}

TEST(Finalize, CoordinatesFollowTheGeometryWhereTheRecordDrifted) {
  const Mesh& m = capsule().mesh;
  const Skeleton s = finalize_skeleton(m, drifted_capsule_record(m));
  check_invariants(m, s, "capsule with a drifted record");
  ASSERT_EQ(s.branches.size(), 1u) << "one branch";
  EXPECT_NEAR(s.branches[0].length, 2.0, 1e-9) << "the branch should be the straight axis";
  // The drifted vertices sit up to 0.5 from the nodes that own them; their coordinates must
  // still be their own cross-section of the axis (up to the coordinate smoothing).
  EXPECT_LT(worst_axis_offset(m, s), 0.03)
      << "the continuous coordinate follows the drifted record instead of the geometry";
}

TEST(Finalize, ProjectionOptions) {
  const Mesh& m = capsule().mesh;
  const RawSkeleton raw = drifted_capsule_record(m);
  FinalizeStats st;
  const Skeleton s = finalize_skeleton(m, raw, FinalizeOptions(), &st);
  EXPECT_GT(st.reprojected_vertices, 0) << "the drifted vertices should be counted";
  // "window" keeps the method's record: the drifted vertices stay near the nodes that own them.
  FinalizeOptions window;
  window.projection = "window";
  FinalizeStats st_w;
  const Skeleton s_w = finalize_skeleton(m, raw, window, &st_w);
  check_invariants(m, s_w, "capsule with a drifted record, window projection");
  EXPECT_EQ(st_w.reprojected_vertices, 0) << "window projection reprojects nothing";
  EXPECT_GT(worst_axis_offset(m, s_w), 0.15) << "window projection should follow the record";
  // On an honest record both agree.
  RawSkeleton honest = raw;
  for (int i = 0; i < m.num_vertices(); ++i)
    honest.vertex_node[static_cast<size_t>(i)] =
        static_cast<int>(std::lround((std::clamp(m.V(i, 0), -1.0, 1.0) + 1.0) / 0.1));
  FinalizeStats st_h;
  const Skeleton a = finalize_skeleton(m, honest, FinalizeOptions(), &st_h);
  const Skeleton b = finalize_skeleton(m, honest, window);
  double diff = 0;
  for (int i = 0; i < m.num_vertices(); ++i)
    diff = std::max(diff, std::abs(a.vertex_coord[static_cast<size_t>(i)].t -
                                   b.vertex_coord[static_cast<size_t>(i)].t));
  EXPECT_LT(diff, 1e-12) << "visible and window projections differ on an honest record";
  EXPECT_EQ(st_h.reprojected_vertices, 0) << "nothing to reproject on an honest record";
  FinalizeOptions bad;
  bad.projection = "nearest";
  EXPECT_THROW(finalize_skeleton(m, raw, bad), InvalidInputError) << "unknown projection";
}

// ---------------------------------------------------------------------------------------------
TEST(Skeletonize, SmallExamples) {
  struct Case {
    const char* file;
    int min_terminals, max_terminals;
  };
  for (const Case& c : {Case{"triceratops.off", 8, 8}, Case{"cow.off", 7, 11}}) {
    const std::string path = example_mesh(c.file);
    if (path.empty()) {
      std::cerr << "skipping " << c.file << " (run scripts/fetch-examples.sh)\n";
      continue;
    }
    const LoadedMesh lm = load_mesh(path);
    const Skeleton s = run_skeletonize(SkeletonizeOptions(), lm.mesh);
    check_invariants(lm.mesh, s, c.file);
    EXPECT_GE(static_cast<int>(s.terminals.size()), c.min_terminals) << c.file << ": terminals";
    EXPECT_LE(static_cast<int>(s.terminals.size()), c.max_terminals) << c.file << ": terminals";
  }
}

TEST(Skeletonize, SameTerminalCountInBothPoses) {
  // The small pair only (4.3k vertices); horse0/horse5 are in DISABLED_QualityReport.
  for (const auto& [a, b] :
       {std::pair<const char*, const char*>{"tosca/wolf0.off", "tosca/wolf1.off"}}) {
    const std::string pa = shared_data(a), pb = shared_data(b);
    if (pa.empty() || pb.empty()) {
      std::cerr << "skipping " << a << " / " << b << " (../shared/data absent)\n";
      continue;
    }
    const LoadedMesh ma = load_mesh(pa), mb = load_mesh(pb);
    const Skeleton sa = run_skeletonize(SkeletonizeOptions(), ma.mesh);
    const Skeleton sb = run_skeletonize(SkeletonizeOptions(), mb.mesh);
    check_invariants(ma.mesh, sa, a, false);
    check_invariants(mb.mesh, sb, b, false);
    EXPECT_EQ(sa.terminals.size(), sb.terminals.size())
        << a << " and " << b << ": different terminal counts for two poses of one shape";
  }
}

// ---------------------------------------------------------------------------------------------
TEST(SkeletonizeCli, WritesDocumentAndPlys) {
  const std::string dir = temp_dir("skel-cli");
  const std::string mesh = write_text(dir, "capsule.off", off_text(capsule().mesh));
  const std::string out = dir + "/capsule.skel.json";
  std::string log;
  const int rc = run_command(stage_binary("skeletonize") + " --mesh " + mesh + " --out " + out +
                                 " --ply-skeleton " + dir + "/s.ply --ply-map " + dir + "/m.ply -q",
                             &log);
  ASSERT_EQ(rc, 0) << "xparam-skeletonize failed: " << log;
  const json doc = read_json_document(out, "skeleton", 1);
  EXPECT_EQ(doc.at("provenance").at("tool"), "xparam-skeletonize") << "provenance tool";
  EXPECT_EQ(doc.at("provenance").at("inputs").at(0).at("role"), "mesh") << "provenance input";
  EXPECT_EQ(doc.at("provenance").at("parameters").at("method"), "mcf") << "provenance params";
  EXPECT_TRUE(std::filesystem::exists(dir + "/s.ply")) << "--ply-skeleton not written";
  EXPECT_TRUE(std::filesystem::exists(dir + "/m.ply")) << "--ply-map not written";
  std::ifstream ply(dir + "/s.ply");
  std::string text((std::istreambuf_iterator<char>(ply)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("element edge"), std::string::npos) << "skeleton PLY lacks edges";
}

TEST(SkeletonizeCli, BadMeshExitsThreeAndWritesNothing) {
  const std::string dir = temp_dir("skel-bad");
  // Two disjoint tetrahedra: two components.
  const std::string two =
      write_text(dir, "two.off",
                 "OFF\n8 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 0 0\n6 0 0\n5 1 0\n5 0 1\n"
                 "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 4 6 5\n3 4 5 7\n3 4 7 6\n3 5 6 7\n");
  // A disc (fan of 150 triangles): open, its hole is beyond the filling limit.
  std::ostringstream disc;
  disc << "OFF\n151 150 0\n0 0 0\n";
  for (int k = 0; k < 150; ++k)
    disc << std::cos(2 * M_PI * k / 150) << " " << std::sin(2 * M_PI * k / 150) << " 0\n";
  for (int k = 0; k < 150; ++k) disc << "3 0 " << 1 + k << " " << 1 + (k + 1) % 150 << "\n";
  const std::string open = write_text(dir, "open.off", disc.str());
  // Three triangles on one edge: non-manifold.
  const std::string nonmanifold =
      write_text(dir, "nonmanifold.off",
                 "OFF\n5 3 0\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n0 0 1\n3 0 1 2\n3 1 0 3\n3 0 1 4\n");
  const std::string garbage = write_text(dir, "garbage.off", "OFF\nthis is not a mesh\n");
  for (const std::string& bad : {two, open, nonmanifold, garbage, dir + "/missing.off"}) {
    const std::string out = dir + "/out.skel.json";
    std::string log;
    const int rc = run_command(stage_binary("skeletonize") + " --mesh " + bad + " --out " + out +
                                   " --ply-skeleton " + dir + "/s.ply",
                               &log);
    EXPECT_EQ(rc, 3) << bad << ": expected exit code 3, log: " << log;
    EXPECT_FALSE(std::filesystem::exists(out)) << bad << ": output written for a bad mesh";
    EXPECT_FALSE(std::filesystem::exists(dir + "/s.ply")) << bad << ": PLY written for a bad mesh";
    EXPECT_NE(log.find("error"), std::string::npos) << bad << ": no error message: " << log;
  }
}

TEST(SkeletonizeCli, UnknownMethodIsAUsageError) {
  const std::string dir = temp_dir("skel-method");
  const std::string mesh = write_text(dir, "capsule.off", off_text(capsule().mesh));
  std::string log;
  const int rc = run_command(
      stage_binary("skeletonize") + " --mesh " + mesh + " --out " + dir + "/o.json --method bogus",
      &log);
  EXPECT_EQ(rc, 2) << "unknown method: expected exit code 2, log: " << log;
  EXPECT_FALSE(std::filesystem::exists(dir + "/o.json")) << "output written for a usage error";
}

// ---------------------------------------------------------------------------------------------
// Quality report over all examples and ../shared/data (slow; run with
// --gtest_also_run_disabled_tests --gtest_filter='*QualityReport*').
TEST(Skeletonize, DISABLED_QualityReport) {
  std::vector<std::string> paths;
  for (const char* f : {"cow.off", "bull.off", "camel.off", "triceratops.off", "diplodocus.off",
                        "homer.off", "man.off"}) {
    const std::string p = example_mesh(f);
    if (!p.empty()) paths.push_back(p);
  }
  for (const char* f : {"tosca/wolf0.off", "tosca/wolf1.off", "tosca/wolf2.off", "tosca/horse0.off",
                        "tosca/horse5.off", "tosca/cat0.off", "tosca/cat1.off", "tosca/dog0.off",
                        "tosca/dog3.off", "tosca/centaur0.off", "tosca/centaur1.off"}) {
    const std::string p = shared_data(f);
    if (!p.empty()) paths.push_back(p);
  }
  if (const char* only = std::getenv("XPARAM_SKEL_ONLY")) paths = {only};
  for (const std::string& p : paths) {
    const LoadedMesh lm = load_mesh(p);
    const std::clock_t c0 = std::clock();
    const Skeleton s = run_skeletonize(SkeletonizeOptions(), lm.mesh);
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    int outside = 0;
    for (const auto& n : s.nodes)
      if (winding_number(lm.mesh, n.position) < 0.5) ++outside;
    std::cout << std::filesystem::path(p).filename().string() << ": V " << lm.mesh.num_vertices()
              << ", terminals " << s.terminals.size() << ", junctions " << s.junctions.size()
              << ", nodes " << s.nodes.size() << ", branches " << s.branches.size() << ", outside "
              << outside << ", cpu " << cpu << " s\n";
    check_invariants(lm.mesh, s, p, false);
  }
}
