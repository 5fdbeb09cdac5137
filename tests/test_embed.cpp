// Tests of the disk embedding machinery (mean-value weights, DiskSolver, L2 stretch, part
// meshes) and of the embed stage (run_embed, embedding JSON, the xparam-embed CLI).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include "common/disk_embedding.h"
#include "common/embedding_io.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/l2_stretch.h"
#include "common/log.h"
#include "common/mean_value_weights.h"
#include "common/mesh_io.h"
#include "common/part_mesh.h"
#include "common/parts.h"
#include "common/sha256.h"
#include "common/synthetic_shapes.h"
#include "stages/embed/embed.h"
#include "stages/embed/twist_search.h"
#include "test_support.h"

using namespace xparam;

using xparam::testing::boundary_loops;
using xparam::testing::make_side;

namespace {

// The stages log per part; keep the test output readable.
const bool kQuietLogs = [] {
  set_log_level(LogLevel::kQuiet);
  return true;
}();

// Deterministic pseudo-random number in [-1, 1].
double jitter(int i, int salt) {
  const double x = std::sin(12.9898 * i + 78.233 * salt) * 43758.5453;
  return 2 * (x - std::floor(x)) - 1;
}

// A jittered planar grid on [-1,1]^2 (z = 0), (n+1)^2 vertices, counter-clockwise from +Z.
Mesh planar_grid(int n, double jitter_amount = 0.25) {
  Mesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  const double h = 2.0 / n;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      const int i = y * (n + 1) + x;
      double px = -1 + x * h, py = -1 + y * h;
      if (x > 0 && x < n && y > 0 && y < n) {
        px += jitter_amount * h * jitter(i, 1);
        py += jitter_amount * h * jitter(i, 2);
      }
      m.V.row(i) << px, py, 0;
    }
  m.F.resize(2 * n * n, 3);
  int f = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int a = y * (n + 1) + x, b = a + 1, c = a + n + 1, d = c + 1;
      if ((x + y) % 2 == 0) {
        m.F.row(f++) << a, b, d;
        m.F.row(f++) << a, d, c;
      } else {
        m.F.row(f++) << a, b, c;
        m.F.row(f++) << b, d, c;
      }
    }
  return m;
}

Eigen::MatrixXd loop_points(const PartMesh& pm) {
  Eigen::MatrixXd P(static_cast<Eigen::Index>(pm.circle.size()), 3);
  for (size_t k = 0; k < pm.circle.size(); ++k)
    P.row(static_cast<Eigen::Index>(k)) = pm.mesh.V.row(pm.circle[k]);
  return P;
}

const SyntheticShape& capsule() {
  static const SyntheticShape s = make_capsule(CapsuleOptions());
  return s;
}

// The capsule cut by the plane x = 0 into two halves overlapping in the band |x| < band.
Segmentation capsule_halves(const Mesh& source, const Mesh& target, double band = 0.1) {
  Segmentation seg;
  seg.source_vertices = source.num_vertices();
  seg.source_faces = source.num_faces();
  seg.target_vertices = target.num_vertices();
  seg.target_faces = target.num_faces();
  auto faces_of = [](const Mesh& m, int side, double band) {
    std::vector<int> f;
    for (int i = 0; i < m.num_faces(); ++i) {
      const double cx = (m.V(m.F(i, 0), 0) + m.V(m.F(i, 1), 0) + m.V(m.F(i, 2), 0)) / 3;
      if (side == 0 ? cx < band : cx > -band) f.push_back(i);
    }
    return f;
  };
  for (int k = 0; k < 2; ++k) {
    Part p;
    p.id = k;
    p.source = make_side(source, faces_of(source, k, band));
    p.target = make_side(target, faces_of(target, k, band));
    MatchingPoint mp;
    mp.source_vertex = p.source.boundaries[0].vertices[0];
    mp.target_vertex = p.target.boundaries[0].vertices[0];
    p.matching_points.push_back(mp);
    seg.parts.push_back(p);
  }
  return seg;
}

}  // namespace

TEST(MeanValueWeights, PositiveAndLinearPrecisionOnPlanarPatch) {
  const Mesh m = planar_grid(12);
  MeanValueReport rep;
  EdgeWeights w = mean_value_weights(m.V, m.F, &rep);
  EXPECT_EQ(rep.floored_weights, 0) << "no weight of a clean planar patch should need the floor";
  for (double x : w.weight) ASSERT_GT(x, 0) << "mean-value weights must be positive";
  // Reproduction: sum_j w_ij (v_j - v_i) = 0 at every interior vertex.
  const int n = 12;
  for (int y = 1; y < n; ++y)
    for (int x = 1; x < n; ++x) {
      const int i = y * (n + 1) + x;
      Eigen::Vector3d s = Eigen::Vector3d::Zero();
      double ws = 0;
      for (int e = w.offset[i]; e < w.offset[i + 1]; ++e) {
        s += w.weight[e] * (m.V.row(w.neighbor[e]) - m.V.row(i)).transpose();
        ws += w.weight[e];
      }
      EXPECT_LT(s.norm() / ws, 1e-12) << "vertex " << i << " is not reproduced by its weights";
    }
}

TEST(DiskSolver, AffineBoundaryReproducesAffineInteriorForEverySolver) {
  const int n = 16;
  const Mesh m = planar_grid(n);
  EdgeWeights w = mean_value_weights(m.V, m.F);
  normalize_rows(w);
  std::vector<int> boundary;
  for (int i = 0; i < m.num_vertices(); ++i) {
    const int x = i % (n + 1), y = i / (n + 1);
    if (x == 0 || y == 0 || x == n || y == n) boundary.push_back(i);
  }
  Eigen::Matrix2d A;
  A << 0.7, -0.4, 0.3, 1.2;
  const Eigen::Vector2d t(0.25, -0.5);
  Eigen::MatrixXd expect(m.num_vertices(), 2);
  for (int i = 0; i < m.num_vertices(); ++i)
    expect.row(i) = (A * m.V.row(i).head<2>().transpose() + t).transpose();
  for (auto kind :
       {DiskSolverKind::kSparseLU, DiskSolverKind::kGmresStaleLU, DiskSolverKind::kBiCGSTABStaleLU,
        DiskSolverKind::kGmresStaleLDLT, DiskSolverKind::kLdu, DiskSolverKind::kGmresStaleLdu}) {
    DiskSolverOptions o;
    o.kind = kind;
    DiskSolver solver(w, boundary, o);
    Eigen::MatrixXd uv = Eigen::MatrixXd::Zero(m.num_vertices(), 2);
    for (int b : boundary) uv.row(b) = expect.row(b);
    solver.solve(w, uv);
    EXPECT_LT((uv - expect).cwiseAbs().maxCoeff(), 1e-9)
        << to_string(kind) << ": mean-value coordinates must have linear precision";
    const FlipCount fc = count_flips(uv, m.F);
    EXPECT_EQ(fc.total(), 0) << to_string(kind) << ": the affine image has no flips";
    // A second solve with perturbed weights uses the stale factor (iterative kinds).
    EdgeWeights w2 = w;
    for (size_t e = 0; e < w2.weight.size(); ++e)
      w2.weight[e] *= 1.0 + 0.2 * jitter(static_cast<int>(e), 3);
    normalize_rows(w2);
    Eigen::MatrixXd uv2 = uv;
    solver.solve(w2, uv2);
    DiskSolverOptions lo;
    lo.kind = DiskSolverKind::kSparseLU;
    DiskSolver ref(w, boundary, lo);
    Eigen::MatrixXd uvr = uv;
    ref.solve(w2, uvr);
    EXPECT_LT((uv2 - uvr).cwiseAbs().maxCoeff(), 1e-8)
        << to_string(kind) << ": warm-started solve must agree with an exact LU solve";
  }
}

TEST(DiskSolver, RejectsNonPositiveWeights) {
  const Mesh m = planar_grid(4);
  EdgeWeights w = mean_value_weights(m.V, m.F);
  std::vector<int> boundary;
  for (int i = 0; i < m.num_vertices(); ++i) {
    const int x = i % 5, y = i / 5;
    if (x == 0 || y == 0 || x == 4 || y == 4) boundary.push_back(i);
  }
  DiskSolver solver(w, boundary);
  const int interior = 6;  // (1, 1)
  w.weight[w.offset[interior]] = 0;
  Eigen::MatrixXd uv = Eigen::MatrixXd::Zero(m.num_vertices(), 2);
  EXPECT_THROW(solver.solve(w, uv), AlgorithmError) << "a zero weight must be refused";
  w.weight[w.offset[interior]] = -1;
  EXPECT_THROW(solver.solve(w, uv), AlgorithmError) << "a negative weight must be refused";
}

TEST(CircleByArcLength, AnchorsLandAtTheirAngles) {
  Eigen::MatrixXd P(8, 3);
  for (int i = 0; i < 8; ++i) P.row(i) << std::cos(i * 0.5 + 0.1 * i * i), 2 * std::sin(i * 0.5), 0;
  Eigen::MatrixXd uv = circle_by_arc_length(P, {{3, 0.0}, {6, 2.0}});
  EXPECT_NEAR(uv(3, 0), 1.0, 1e-12) << "first anchor at angle 0";
  EXPECT_NEAR(uv(3, 1), 0.0, 1e-12) << "first anchor at angle 0";
  EXPECT_NEAR(std::atan2(uv(6, 1), uv(6, 0)), 2.0, 1e-12) << "second anchor at its angle";
  // Counter-clockwise: angles increase along the loop from the first anchor.
  double prev = -1;
  for (int m = 0; m < 8; ++m) {
    const int v = (3 + m) % 8;
    double a = std::atan2(uv(v, 1), uv(v, 0));
    if (a < 0) a += 2 * M_PI;
    if (m == 0) a = 0;
    EXPECT_GT(a, prev) << "angles must increase along the loop";
    prev = a;
    EXPECT_NEAR(uv.row(v).norm(), 1.0, 1e-12) << "on the unit circle";
  }
}

TEST(L2Stretch, IsometryUpToScaleIsOne) {
  const Mesh m = planar_grid(6);
  Eigen::MatrixXd uv = 0.3 * m.V.leftCols(2);
  StretchResult s = l2_stretch(m.V, uv, m.F);
  EXPECT_NEAR(s.l2, 1.0, 1e-12) << "a scaled isometry has normalised L2 stretch 1";
  for (int i = 0; i < m.num_vertices(); ++i) EXPECT_NEAR(s.vertex[i], 1.0, 1e-12) << "vertex " << i;
  // A 2:1 anisotropic scaling: sigma = sqrt((4 + 1) / 2) / sqrt(2) relative to area scale.
  Eigen::MatrixXd uv2 = m.V.leftCols(2);
  uv2.col(0) *= 0.5;
  StretchResult s2 = l2_stretch(m.V, uv2, m.F);
  EXPECT_NEAR(s2.l2, std::sqrt((4.0 + 1.0) / 2.0) * std::sqrt(0.5), 1e-12)
      << "anisotropic scaling stretch";
  EXPECT_NEAR(triangle_l2_stretch(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                  Eigen::Vector3d(0, 1, 0), Eigen::Vector2d(0, 0),
                                  Eigen::Vector2d(0, 1), Eigen::Vector2d(1, 0)),
              kInfiniteStretch, 0)
      << "a flipped triangle has infinite stretch";
}

TEST(Embed, PlanarConvexPatchHasNoFlips) {
  const Mesh m = planar_grid(20);
  std::vector<int> all(static_cast<size_t>(m.num_faces()));
  for (int f = 0; f < m.num_faces(); ++f) all[static_cast<size_t>(f)] = f;
  PartSide side = make_side(m, all);
  ASSERT_EQ(side.boundaries.size(), 1u) << "a grid has one boundary loop";
  PartMesh pm = build_part_mesh(m, side, "test", "patch");
  Eigen::MatrixXd circle = circle_by_arc_length(loop_points(pm), {{0, 0.0}});
  EmbedOptions o;
  EmbeddedSide es = embed_part_side(pm, circle, o, "patch");
  EXPECT_EQ(es.stats.flipped, 0) << "no flipped triangles";
  EXPECT_EQ(es.stats.degenerate, 0) << "no degenerate triangles";
  EXPECT_EQ(count_flips(es.uv, es.faces).total(), 0) << "recount agrees";
  for (int i = 0; i < es.uv.rows(); ++i)
    EXPECT_LE(es.uv.row(i).norm(), 1 + 1e-12) << "inside the disk";
  EXPECT_LE(es.stats.l2_stretch_final, es.stats.l2_stretch_initial) << "stretch must not increase";
}

TEST(Embed, StretchNeverIncreasesUnderYbsIterations) {
  const Mesh& m = capsule().mesh;
  Segmentation seg = capsule_halves(m, m);
  PartMesh pm = build_part_mesh(m, seg.parts[0].source, "test", "half");
  Eigen::MatrixXd circle = circle_by_arc_length(loop_points(pm), {{0, 0.0}});
  double prev = std::numeric_limits<double>::infinity();
  double first = 0;
  for (int cap = 0; cap <= 6; ++cap) {
    EmbedOptions o;
    o.stretch_iterations = cap;
    o.stretch_min_decrease = 0;  // run to the cap unless the stretch stops decreasing
    EmbeddedSide es = embed_part_side(pm, circle, o, "half");
    if (cap == 0) first = es.stats.l2_stretch_final;
    EXPECT_LE(es.stats.l2_stretch_final, prev * (1 + 1e-12))
        << "L2 stretch increased with " << cap << " YBS iterations";
    EXPECT_LE(es.stats.l2_stretch_final, es.stats.l2_stretch_initial)
        << "final stretch above the initial one";
    EXPECT_EQ(es.stats.flipped + es.stats.degenerate, 0) << "flips after " << cap << " iterations";
    prev = es.stats.l2_stretch_final;
  }
  EXPECT_LT(prev, first) << "YBS iterations should lower the stretch of a capsule half";
}

TEST(Embed, PartWithThreeLoopsTwoFilled) {
  StarOptions so;
  so.arms = 3;
  const SyntheticShape star = make_star(so);
  const Mesh& m = star.mesh;
  std::vector<int> hub;
  for (int f = 0; f < m.num_faces(); ++f) {
    Eigen::Vector3d c =
        (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))).transpose() / 3;
    if (c.norm() < 0.75) hub.push_back(f);
  }
  PartSide side = make_side(m, hub, 1);
  ASSERT_EQ(side.boundaries.size(), 3u) << "the hub of a 3-arm star has 3 boundary loops";
  PartMesh pm = build_part_mesh(m, side, "test", "hub");
  EXPECT_EQ(pm.num_vertices() - pm.num_real_vertices, 2) << "two temporary vertices";
  for (int i = pm.num_real_vertices; i < pm.num_vertices(); ++i) {
    EXPECT_TRUE(pm.is_temporary(i)) << "temporary flag";
    EXPECT_GE(pm.temporary_loop[static_cast<size_t>(i)], 0) << "temporary vertex names its loop";
    EXPECT_NE(pm.temporary_loop[static_cast<size_t>(i)], 1) << "the open loop is not filled";
  }
  Eigen::MatrixXd circle = circle_by_arc_length(loop_points(pm), {{0, 0.0}});
  EmbeddedSide es = embed_part_side(pm, circle, EmbedOptions(), "hub");
  EXPECT_EQ(es.stats.flipped, 0) << "3-loop part: flipped triangles";
  EXPECT_EQ(es.stats.degenerate, 0) << "3-loop part: degenerate triangles";
  EXPECT_EQ(es.stats.temporary_vertices, 2) << "stats count the temporary vertices";
  int fans = 0;
  for (int g : es.global_faces) fans += g < 0 ? 1 : 0;
  EXPECT_EQ(fans, static_cast<int>(side.boundaries[0].vertices.size() +
                                   side.boundaries[2].vertices.size()))
      << "one fan triangle per edge of each closed loop";
}

TEST(Embed, CapsuleHalvesMatchingPointsAndRoundTrip) {
  const Mesh& m = capsule().mesh;
  ShapeTransform tr;
  tr.rotation = random_rotation(7);
  tr.scale = 1.7;
  tr.translation = Eigen::Vector3d(0.3, -1, 2);
  const SyntheticShape moved = transform_shape(capsule(), tr).shape;
  // The cut must be made in the capsule's frame: select faces on the source, same ids.
  Segmentation seg = capsule_halves(m, m);
  for (auto& p : seg.parts) p.target = p.source;
  for (auto& p : seg.parts) {
    // Two matching points: the loop's first vertex and the one a third of the way round.
    const auto& loop = p.source.boundaries[0].vertices;
    MatchingPoint mp2;
    mp2.source_vertex = mp2.target_vertex = loop[loop.size() / 3];
    p.matching_points[0].target_vertex = p.matching_points[0].source_vertex;
    p.matching_points.push_back(mp2);
  }
  EmbedOptions o;
  Embedding emb = run_embed(o, seg, m, moved.mesh, "parts.json");
  ASSERT_EQ(emb.parts.size(), 2u) << "two part pairs";
  for (const auto& p : emb.parts) {
    ASSERT_EQ(p.matching_angles.size(), 2u) << "two matching angles";
    for (const auto* side : {&p.source, &p.target}) {
      EXPECT_EQ(side->stats.flipped + side->stats.degenerate, 0) << "part " << p.id << " flips";
      const int a = side->circle[0];
      EXPECT_NEAR(side->uv(a, 0), 1.0, 1e-12) << "matching point 1 at angle 0";
      EXPECT_NEAR(side->uv(a, 1), 0.0, 1e-12) << "matching point 1 at angle 0";
      const int b = side->circle[side->circle.size() / 3];
      EXPECT_NEAR(std::atan2(side->uv(b, 1), side->uv(b, 0)), p.matching_angles[1], 1e-12)
          << "matching point 2 at its angle";
    }
    // A similarity transform does not change the mean-value embedding.
    EXPECT_LT((p.source.uv - p.target.uv).cwiseAbs().maxCoeff(), 1e-8)
        << "part " << p.id << ": a rotated, scaled copy must embed identically";
    EXPECT_TRUE(p.twist_energy.empty() && p.twist == 0)
        << "part " << p.id << ": two matching points must not be turned by the twist search";
  }
  json doc = embedding_to_json(emb);
  Embedding back = embedding_from_json(
      parse_json_document(format_json(doc), "e.json", "embedding", 1), "e.json");
  ASSERT_EQ(back.parts.size(), emb.parts.size()) << "round trip part count";
  for (size_t k = 0; k < emb.parts.size(); ++k) {
    EXPECT_EQ(back.parts[k].source.vertices, emb.parts[k].source.vertices) << "round trip ids";
    EXPECT_EQ(back.parts[k].target.faces, emb.parts[k].target.faces) << "round trip faces";
    EXPECT_LT((back.parts[k].source.uv - emb.parts[k].source.uv).cwiseAbs().maxCoeff(), 1e-15)
        << "round trip uv exact";
    EXPECT_EQ(back.parts[k].source.stats.iterations, emb.parts[k].source.stats.iterations)
        << "round trip stats";
  }
  // Same result with one thread (no dependence on scheduling).
  o.threads = 1;
  Embedding one = run_embed(o, seg, m, moved.mesh, "parts.json");
  EXPECT_EQ(format_json(embedding_to_json(one)), format_json(doc))
      << "thread count changed the output";
}

TEST(Embed, TwistSearchRunsPerPartAndKeepsAnExactCopy) {
  // One automatic matching point per part on a rotated, scaled copy: the twist search runs on
  // every part, finds the copy's own rotation (no turn, composite energy 4 = an isometry up to
  // the area scale), and its record survives the JSON round trip.
  const Mesh& m = capsule().mesh;
  ShapeTransform tr;
  tr.rotation = random_rotation(3);
  tr.scale = 0.6;
  const SyntheticShape moved = transform_shape(capsule(), tr).shape;
  Segmentation seg = capsule_halves(m, m);
  for (auto& p : seg.parts) {
    p.target = p.source;
    ASSERT_EQ(p.matching_points.size(), 1u) << "capsule halves have one matching point";
    p.matching_points[0].target_vertex = p.matching_points[0].source_vertex;
  }
  const Embedding emb = run_embed(EmbedOptions(), seg, m, moved.mesh, "parts.json");
  for (const auto& p : emb.parts) {
    ASSERT_EQ(p.twist_energy.size(), 2u) << "part " << p.id << ": twist search did not run";
    EXPECT_EQ(p.twist, 0.0) << "part " << p.id << ": an exact copy must not be turned";
    EXPECT_NEAR(p.twist_energy[0], 4.0, 1e-3) << "part " << p.id << ": copy energy";
    EXPECT_LT((p.source.uv - p.target.uv).cwiseAbs().maxCoeff(), 1e-8)
        << "part " << p.id << ": the copy's disks must stay identical";
  }
  const Embedding back = embedding_from_json(
      parse_json_document(format_json(embedding_to_json(emb)), "e.json", "embedding", 1), "e.json");
  for (size_t k = 0; k < emb.parts.size(); ++k) {
    EXPECT_EQ(back.parts[k].twist, emb.parts[k].twist) << "round trip twist";
    EXPECT_EQ(back.parts[k].twist_energy, emb.parts[k].twist_energy) << "round trip twist energy";
  }
  // With the search off there is no record.
  EmbedOptions off;
  off.twist_search = false;
  for (const auto& p : run_embed(off, seg, m, moved.mesh, "parts.json").parts)
    EXPECT_TRUE(p.twist_energy.empty()) << "part " << p.id << ": search off but recorded";
}

TEST(Embed, RejectsPartsThatDoNotFit) {
  const Mesh& m = capsule().mesh;
  Segmentation seg = capsule_halves(m, m);
  {
    Segmentation bad = seg;
    // The capsule's -X tip vertex is in part 0 but far from its open loop (near x = +0.1).
    int tip = 0;
    for (int v = 0; v < m.num_vertices(); ++v)
      if (m.V(v, 0) < m.V(tip, 0)) tip = v;
    bad.parts[0].matching_points[0].source_vertex = tip;
    try {
      run_embed(EmbedOptions(), bad, m, m, "parts.json");
      ADD_FAILURE() << "a matching point off the open loop was accepted";
    } catch (const InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find("parts.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("part 0"), std::string::npos) << e.what();
    }
  }
  {
    Segmentation bad = seg;
    std::reverse(bad.parts[1].target.boundaries[0].vertices.begin(),
                 bad.parts[1].target.boundaries[0].vertices.end());
    EXPECT_THROW(run_embed(EmbedOptions(), bad, m, m, "parts.json"), InvalidInputError)
        << "a loop in the wrong orientation must be refused";
  }
  {
    Segmentation bad = seg;
    bad.parts[0].source.faces.pop_back();
    EXPECT_THROW(run_embed(EmbedOptions(), bad, m, m, "parts.json"), InvalidInputError)
        << "faces that do not match the listed boundary must be refused";
  }
  {
    Segmentation bad = seg;
    bad.source_vertices += 1;
    EXPECT_THROW(run_embed(EmbedOptions(), bad, m, m, "parts.json"), InvalidInputError)
        << "parts made for another mesh must be refused";
  }
}

TEST(EmbedCli, RunsAndChecksProvenance) {
  const std::string bin = xparam::testing::stage_binary("embed");
  if (!std::ifstream(bin)) GTEST_SKIP() << "xparam-embed not built";
  const std::string dir = xparam::testing::temp_dir("embed_cli");
  const Mesh& m = capsule().mesh;
  write_mesh(dir + "/s.off", m);
  Mesh other = m;
  other.V *= 2.0;
  write_mesh(dir + "/t.off", other);
  write_mesh(dir + "/u.off", m);
  std::ofstream(dir + "/u.off", std::ios::app) << "\n";  // same mesh, different bytes
  Segmentation seg = capsule_halves(m, other);
  json doc = segmentation_to_json(seg);
  Provenance prov("test", json::object());
  prov.add_input("source_mesh", dir + "/s.off");
  prov.add_input("target_mesh", dir + "/t.off");
  doc["provenance"] = prov.to_json();
  write_json_document(dir + "/parts.json", doc);
  std::string out;
  int rc = xparam::testing::run_command(bin + " -q --parts " + dir + "/parts.json --source-mesh " +
                                            dir + "/s.off --target-mesh " + dir + "/t.off --out " +
                                            dir + "/embed.json",
                                        &out);
  ASSERT_EQ(rc, 0) << "xparam-embed failed: " << out;
  json e = read_json_document(dir + "/embed.json", "embedding", 1);
  EXPECT_EQ(provenance_input_hash(e, "parts"), sha256_file(dir + "/parts.json"))
      << "parts hash recorded";
  Embedding emb = embedding_from_json(e, dir + "/embed.json");
  EXPECT_EQ(emb.parts.size(), 2u) << "two parts written";
  rc = xparam::testing::run_command(bin + " -q --parts " + dir + "/parts.json --source-mesh " +
                                        dir + "/u.off --target-mesh " + dir + "/t.off --out " +
                                        dir + "/embed2.json",
                                    &out);
  EXPECT_EQ(rc, 3) << "a source mesh other than the one of parts.json must give exit 3: " << out;
  EXPECT_NE(out.find("parts.json"), std::string::npos) << "the message names parts.json: " << out;
}

// ---- Twist search ---------------------------------------------------------------------------

namespace {

// A disk-like part: a polar grid (rings x sectors) over an ellipse with a bump, so no rotation
// but the identity maps it onto itself within +-90 degrees; uv = the polar grid on the unit disk.
struct TwistPart {
  PartMesh pm;
  Eigen::MatrixXd uv;
};

TwistPart twist_part(bool round) {
  const int rings = 12, sectors = 64;
  TwistPart t;
  const int nv = 1 + rings * sectors;
  t.pm.mesh.V.resize(nv, 3);
  t.uv.resize(nv, 2);
  t.pm.mesh.V.row(0) << 0, 0, round ? 0.0 : 0.2;
  t.uv.row(0) << 0, 0;
  for (int r = 1; r <= rings; ++r)
    for (int s = 0; s < sectors; ++s) {
      const double rho = static_cast<double>(r) / rings, th = 2 * M_PI * s / sectors;
      const int v = 1 + (r - 1) * sectors + s;
      const double bump = std::exp(-8 * ((rho * std::cos(th) - 0.5) * (rho * std::cos(th) - 0.5) +
                                         (rho * std::sin(th) - 0.2) * (rho * std::sin(th) - 0.2)));
      if (round)
        t.pm.mesh.V.row(v) << rho * std::cos(th), rho * std::sin(th), 0;
      else
        t.pm.mesh.V.row(v) << rho * std::cos(th), 0.6 * rho * std::sin(th),
            0.2 * (1 - rho * rho) + 0.3 * bump;
      t.uv.row(v) << rho * std::cos(th), rho * std::sin(th);
    }
  std::vector<Eigen::Vector3i> faces;
  for (int s = 0; s < sectors; ++s) faces.push_back({0, 1 + s, 1 + (s + 1) % sectors});
  for (int r = 1; r < rings; ++r)
    for (int s = 0; s < sectors; ++s) {
      const int a = 1 + (r - 1) * sectors + s, b = 1 + (r - 1) * sectors + (s + 1) % sectors;
      const int c = a + sectors, d = b + sectors;
      faces.push_back({a, c, d});
      faces.push_back({a, d, b});
    }
  t.pm.mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    t.pm.mesh.F.row(static_cast<Eigen::Index>(f)) = faces[f];
  t.pm.num_real_vertices = nv;
  t.pm.num_real_faces = static_cast<int>(faces.size());
  t.pm.global_vertex.resize(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v) t.pm.global_vertex[static_cast<size_t>(v)] = v;
  t.pm.temporary_loop.assign(static_cast<size_t>(nv), -1);
  t.pm.global_face.resize(faces.size());
  for (size_t f = 0; f < faces.size(); ++f) t.pm.global_face[f] = static_cast<int>(f);
  for (int s = 0; s < sectors; ++s) t.pm.circle.push_back(1 + (rings - 1) * sectors + s);
  t.pm.open_loop = 0;
  return t;
}

}  // namespace

TEST(TwistSearch, RecoversTheRotationOfATwistedTargetDisk) {
  const TwistPart p = twist_part(false);
  for (double deg : {-30.0, -8.0, 20.0, 41.0}) {
    // The target is the same surface with its disk turned by -deg: turning it back is right.
    const Eigen::MatrixXd target_uv = rotate_uv(p.uv, -deg * M_PI / 180);
    const TwistSearchResult r = twist_search(p.pm, p.uv, p.pm, target_uv);
    EXPECT_NEAR(r.best_angle * 180 / M_PI, deg, 0.8)
        << "twist of " << deg << " degrees: wrong minimiser";
    // Small twists of a near-round part barely change the energy: applied from 20 degrees.
    if (std::abs(deg) >= 20) {
      ASSERT_TRUE(r.applied) << deg << " degrees: not applied (energy " << r.energy_at_zero
                             << " -> " << r.energy << ")";
      EXPECT_EQ(r.angle, r.best_angle) << "applied angle differs from the minimiser";
    }
    EXPECT_LT(r.energy, r.energy_at_zero) << deg << " degrees: the energy must drop";
    EXPECT_NEAR(r.energy, 4.0, 0.3) << deg << " degrees: an isometry has energy 4";
  }
}

TEST(TwistSearch, LeavesAnAlignedOrRoundPartAlone) {
  const TwistPart p = twist_part(false);
  const TwistSearchResult same = twist_search(p.pm, p.uv, p.pm, p.uv);
  EXPECT_FALSE(same.applied) << "an aligned part was turned by " << same.angle * 180 / M_PI;
  EXPECT_EQ(same.angle, 0.0) << "angle must be 0 when not applied";
  EXPECT_NEAR(same.energy_at_zero, 4.0, 1e-6) << "the identity has energy 4";
  const TwistPart round = twist_part(true);
  const Eigen::MatrixXd turned = rotate_uv(round.uv, 0.3);
  const TwistSearchResult r = twist_search(round.pm, round.uv, round.pm, turned);
  EXPECT_FALSE(r.applied && std::abs(r.angle) > 0.2)
      << "a flat round disk has no preferred rotation, yet it was turned by "
      << r.angle * 180 / M_PI << " degrees";
}

TEST(TwistSearch, AMinimumAtTheRangesEndIsNotApplied) {
  // A 70-degree twist searched within +-45: the energy keeps falling to the limit.
  const TwistPart p = twist_part(false);
  const Eigen::MatrixXd target_uv = rotate_uv(p.uv, -70 * M_PI / 180);
  const TwistSearchResult r = twist_search(p.pm, p.uv, p.pm, target_uv);
  EXPECT_NEAR(r.best_angle * 180 / M_PI, 45.0, 1e-9) << "the minimiser should be the range's end";
  EXPECT_FALSE(r.applied) << "a minimum at the range's end must not be applied";
  TwistSearchOptions edge;
  edge.interior_only = false;
  EXPECT_TRUE(twist_search(p.pm, p.uv, p.pm, target_uv, edge).applied)
      << "with interior_only off the end minimum must be applied";
}

TEST(TwistSearch, RefusesMismatchedInputs) {
  const TwistPart p = twist_part(false);
  EXPECT_THROW(twist_search(p.pm, p.uv.topRows(3), p.pm, p.uv), InvalidInputError)
      << "short source uv accepted";
  EXPECT_THROW(twist_search(p.pm, p.uv, p.pm, Eigen::MatrixXd::Zero(p.uv.rows(), 3)),
               InvalidInputError)
      << "3-column target uv accepted";
  TwistSearchOptions bad;
  bad.step = 0;
  EXPECT_THROW(twist_search(p.pm, p.uv, p.pm, p.uv, bad), InvalidInputError)
      << "zero step accepted";
}
