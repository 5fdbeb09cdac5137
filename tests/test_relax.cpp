// Tests of the relaxation (stages/relax), point location and the partmap JSON.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>

#include "common/disk_embedding.h"
#include "common/embedding_io.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/locate_in_triangulation.h"
#include "common/log.h"
#include "common/mesh_io.h"
#include "common/part_mesh.h"
#include "common/partmap_io.h"
#include "common/parts.h"
#include "common/sha256.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "common/synthetic_shapes.h"
#include "stages/embed/embed.h"
#include "stages/relax/relax.h"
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

double jitter(int i, int salt) {
  const double x = std::sin(12.9898 * i + 78.233 * salt) * 43758.5453;
  return 2 * (x - std::floor(x)) - 1;
}

// Faces whose centroid has coordinate (centroid - origin).axis on the given side of +-band.
std::vector<int> half_faces(const Mesh& m, const Eigen::Vector3d& origin,
                            const Eigen::Vector3d& axis, int side, double band) {
  std::vector<int> f;
  for (int i = 0; i < m.num_faces(); ++i) {
    const Eigen::Vector3d c =
        (m.V.row(m.F(i, 0)) + m.V.row(m.F(i, 1)) + m.V.row(m.F(i, 2))).transpose() / 3;
    const double x = (c - origin).dot(axis);
    if (side == 0 ? x < band : x > -band) f.push_back(i);
  }
  return f;
}

// A straight skeleton from a to b with `n` nodes; every vertex's coordinate is its projection
// onto the segment.
Skeleton line_skeleton(const Mesh& m, const Eigen::Vector3d& a, const Eigen::Vector3d& b, int n) {
  Skeleton s;
  for (int k = 0; k < n; ++k) {
    SkeletonNode node;
    node.id = k;
    node.position = a + (b - a) * (static_cast<double>(k) / (n - 1));
    s.nodes.push_back(node);
    if (k > 0) s.edges.push_back({k - 1, k});
  }
  rebuild_skeleton_topology(s);
  const bool forward = s.branches[0].nodes.front() == 0;
  const double L = (b - a).norm();
  const Eigen::Vector3d d = (b - a) / L;
  s.mesh_vertices = m.num_vertices();
  s.mesh_faces = m.num_faces();
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double t = std::clamp((m.V.row(v).transpose() - a).dot(d), 0.0, L);
    SkeletonCoordinate c;
    c.branch = 0;
    c.t = forward ? t : L - t;
    c.point = a + t * d;
    s.vertex_coord.push_back(c);
    s.vertex_branch.push_back(0);
    s.vertex_node.push_back(std::clamp(static_cast<int>(std::lround(t / L * (n - 1))), 0, n - 1));
  }
  return s;
}

// Node k of the source maps to node k of the target.
SkeletonMatch identity_match(const Skeleton& source, const Skeleton& target) {
  SkeletonMatch m;
  const SkeletonBranch& b = target.branches[0];
  for (size_t k = 0; k < source.nodes.size(); ++k) {
    SkeletonPoint p;
    p.branch = 0;
    const size_t pos = static_cast<size_t>(
        std::find(b.nodes.begin(), b.nodes.end(), static_cast<int>(k)) - b.nodes.begin());
    p.t = b.arc[pos];
    p.point = target.nodes[k].position;
    m.source_to_target.push_back(p);
  }
  const SkeletonBranch& bs = source.branches[0];
  for (size_t k = 0; k < target.nodes.size(); ++k) {
    SkeletonPoint p;
    p.branch = 0;
    const size_t pos = static_cast<size_t>(
        std::find(bs.nodes.begin(), bs.nodes.end(), static_cast<int>(k)) - bs.nodes.begin());
    p.t = bs.arc[pos];
    p.point = source.nodes[k].position;
    m.target_to_source.push_back(p);
  }
  const int n = static_cast<int>(source.nodes.size());
  m.pairs.push_back({0, 0, 1.0, "manual", "terminal"});
  m.pairs.push_back({n - 1, n - 1, 1.0, "manual", "terminal"});
  return m;
}

// A complete relax problem on two capsule-like meshes cut in halves across their X axis.
struct Problem {
  Mesh source, target;
  Skeleton ssk, tsk;
  SkeletonMatch match;
  Segmentation seg;
  Embedding emb;
  // Ground truth: source point -> expected target point.
  std::function<Eigen::Vector3d(const Eigen::Vector3d&)> truth;
};

const SyntheticShape& capsule(double edge = 0.06) {
  static std::map<double, SyntheticShape> cache;
  auto it = cache.find(edge);
  if (it != cache.end()) return it->second;
  CapsuleOptions o;
  o.mesh.edge_length = edge;
  return cache.emplace(edge, make_capsule(o)).first->second;
}

// Capsule along X (length 2, radius 0.3: cap centres at x = +-1) to a similarity copy of a
// (possibly differently meshed) capsule.
Problem make_problem(const Mesh& source, const Mesh& target_rest, const ShapeTransform& tr,
                     double band = 0.1) {
  Problem p;
  p.source = source;
  p.target = target_rest;
  auto apply = [tr](const Eigen::Vector3d& x) -> Eigen::Vector3d {
    return tr.scale * (tr.rotation * x) + tr.translation;
  };
  for (int v = 0; v < p.target.num_vertices(); ++v)
    p.target.V.row(v) = apply(target_rest.V.row(v).transpose()).transpose();
  const Eigen::Vector3d a(-1.3, 0, 0), b(1.3, 0, 0);
  p.ssk = line_skeleton(p.source, a, b, 27);
  p.tsk = line_skeleton(p.target, apply(a), apply(b), 27);
  p.match = identity_match(p.ssk, p.tsk);
  p.seg.source_vertices = p.source.num_vertices();
  p.seg.source_faces = p.source.num_faces();
  p.seg.target_vertices = p.target.num_vertices();
  p.seg.target_faces = p.target.num_faces();
  for (int k = 0; k < 2; ++k) {
    Part part;
    part.id = k;
    part.source = make_side(
        p.source, half_faces(p.source, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), k, band));
    // Cut the target in its rest frame (the same plane and band as the source).
    part.target = make_side(p.target, half_faces(target_rest, Eigen::Vector3d::Zero(),
                                                 Eigen::Vector3d::UnitX(), k, band));
    // Matching point: the source loop vertex closest to +Y, and its nearest target loop vertex.
    const auto& sl = part.source.boundaries[0].vertices;
    int best = sl[0];
    for (int v : sl)
      if (p.source.V(v, 1) > p.source.V(best, 1)) best = v;
    const auto& tl = part.target.boundaries[0].vertices;
    int tb = tl[0];
    for (int v : tl)
      if ((p.target.V.row(v).transpose() - apply(p.source.V.row(best).transpose())).norm() <
          (p.target.V.row(tb).transpose() - apply(p.source.V.row(best).transpose())).norm())
        tb = v;
    part.matching_points.push_back({best, tb, "user"});
    p.seg.parts.push_back(part);
  }
  p.emb = run_embed(EmbedOptions(), p.seg, p.source, p.target, "parts.json");
  p.truth = [apply](const Eigen::Vector3d& x) { return apply(x); };
  return p;
}

// Mean and max distance between the image of every real source vertex and its true image.
std::pair<double, double> image_error(const Problem& p, const PartMap& pm) {
  double s = 0, mx = 0;
  int c = 0;
  for (size_t i = 0; i < pm.vertices.size(); ++i) {
    if (pm.vertices[i] < 0) continue;
    const double d = (pm.point.row(static_cast<Eigen::Index>(i)).transpose() -
                      p.truth(p.source.V.row(pm.vertices[i]).transpose()))
                         .norm();
    s += d;
    mx = std::max(mx, d);
    ++c;
  }
  return {s / c, mx};
}

const RelaxFiles kFiles{"parts.json", "embed.json", "s.skel.json", "t.skel.json", "match.json"};

}  // namespace

TEST(InterquartileMean, DropsOutliers) {
  std::vector<double> v{1, 1.1, 0.9, 1.05, 0.95, 1.0, 100.0};
  EXPECT_NEAR(interquartile_inlier_mean(v), 1.0, 1e-12) << "the outlier 100 must be dropped";
  EXPECT_NEAR(interquartile_inlier_mean({2.0}), 2.0, 1e-12) << "single value";
  EXPECT_EQ(interquartile_inlier_mean({}), 1.0) << "empty input";
}

TEST(TriangleLocator, AgreesWithBruteForce) {
  // A jittered grid in [-1,1]^2.
  const int n = 30;
  Eigen::MatrixXd uv((n + 1) * (n + 1), 2);
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      const int i = y * (n + 1) + x;
      double px = -1 + 2.0 * x / n, py = -1 + 2.0 * y / n;
      if (x > 0 && x < n && y > 0 && y < n) {
        px += 0.25 * 2.0 / n * jitter(i, 1);
        py += 0.25 * 2.0 / n * jitter(i, 2);
      }
      uv.row(i) << px, py;
    }
  Eigen::MatrixXi F(2 * n * n, 3);
  int f = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int a = y * (n + 1) + x, b = a + 1, c = a + n + 1, d = c + 1;
      F.row(f++) << a, b, d;
      F.row(f++) << a, d, c;
    }
  for (bool convex : {false, true}) {
    TriangleLocator loc(uv, F, convex);
    int hint = -1;
    for (int q = 0; q < 2000; ++q) {
      const Eigen::Vector2d p(1.1 * jitter(q, 5), 1.1 * jitter(q, 6));
      const PointLocation r = loc.locate(p, hint);
      const bool inside = std::abs(p.x()) <= 1 && std::abs(p.y()) <= 1;
      EXPECT_EQ(r.inside, inside) << "query " << q << " inside flag";
      ASSERT_GE(r.face, 0) << "a face is always returned";
      Eigen::Vector2d back = Eigen::Vector2d::Zero();
      for (int k = 0; k < 3; ++k) back += r.bary[k] * uv.row(F(r.face, k)).transpose();
      if (inside) {
        EXPECT_LT((back - p).norm(), 1e-12)
            << "query " << q << ": barycentric coordinates reproduce p";
      } else {
        const Eigen::Vector2d clamped = p.cwiseMax(-1).cwiseMin(1);
        EXPECT_LT((back - clamped).norm(), 1e-12) << "query " << q << ": closest boundary point";
        EXPECT_NEAR(r.distance, (p - clamped).norm(), 1e-12) << "query " << q << ": distance";
      }
      EXPECT_GE(r.bary.minCoeff(), 0) << "barycentric coordinates are clamped";
      hint = q % 7 == 0 ? -1 : r.face;  // sometimes without a hint (grid)
    }
    EXPECT_GT(loc.stats().walk_steps, 0) << "walks were used";
    EXPECT_GT(loc.stats().grid_queries, 0) << "the grid was used";
    // Moved vertices: the same queries against a scaled copy.
    loc.update_positions(2.0 * uv);
    for (int q = 0; q < 200; ++q) {
      const Eigen::Vector2d p(1.9 * jitter(q, 7), 1.9 * jitter(q, 8));
      const PointLocation r = loc.locate(p, q % 2 ? -1 : 0);
      Eigen::Vector2d back = Eigen::Vector2d::Zero();
      for (int k = 0; k < 3; ++k) back += r.bary[k] * 2.0 * uv.row(F(r.face, k)).transpose();
      EXPECT_TRUE(r.inside) << "after update_positions, query " << q;
      EXPECT_LT((back - p).norm(), 1e-12) << "after update_positions, query " << q;
    }
  }
}

TEST(Relax, IdenticalCopyConvergesToIdentity) {
  const Mesh& m = capsule().mesh;
  Problem p = make_problem(m, m, ShapeTransform());
  std::vector<RelaxPartInput> in =
      prepare_relax(p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  const double h = mean_edge_length(m);
  // Iterate for real (not stopped by the energy rule, which would return the initial state).
  RelaxOptions o;
  o.max_iterations = 30;
  o.patience = 1000;
  for (size_t k = 0; k < in.size(); ++k) {
    RelaxTrace trace;
    PartMap pm = relax_part(o, in[k], "part " + std::to_string(k), &trace);
    EXPECT_EQ(pm.stats.iterations, 30) << "part " << k << ": all iterations run";
    for (size_t it = 0; it < trace.mapping_error.size(); ++it)
      EXPECT_LT(trace.mapping_error[it], 1e-9)
          << "part " << k << ": mapping error in iteration " << it;
    EXPECT_GT(trace.max_displacement.back(), 0) << "part " << k << ": the disks do move";
    for (size_t it = 0; it < trace.flips.size(); ++it)
      EXPECT_EQ(trace.flips[it], 0) << "part " << k << ": flips after solve " << it;
    EXPECT_LT(pm.stats.mapping_error_initial, 1e-9)
        << "part " << k << ": identical copies start at the identity";
    EXPECT_LT(pm.stats.mapping_error_final, 2e-3) << "part " << k << ": mapping error must stay ~0";
    const auto [mean, mx] = image_error(p, pm);
    EXPECT_LT(mean, 0.25 * h) << "part " << k << ": mean distance of images from the identity";
    EXPECT_LT(mx, 1.5 * h) << "part " << k << ": max distance of images from the identity";
    EXPECT_EQ(pm.stats.flipped + pm.stats.degenerate, 0) << "part " << k << ": final flips";
  }
}

TEST(Relax, RotatedScaledCopyConvergesToTheSimilarity) {
  const Mesh& m = capsule().mesh;
  ShapeTransform tr;
  tr.rotation = random_rotation(11);
  tr.scale = 0.6;
  tr.translation = Eigen::Vector3d(1, 2, -3);
  Problem p = make_problem(m, m, tr);
  RelaxOptions o;
  o.max_iterations = 30;
  o.patience = 1000;
  PartMapSet maps = run_relax(o, p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  const double h = mean_edge_length(m) * tr.scale;
  std::vector<RelaxPartInput> in =
      prepare_relax(p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  for (size_t k = 0; k < in.size(); ++k) {
    RelaxTrace trace;
    relax_part(o, in[k], "part " + std::to_string(k), &trace);
    EXPECT_EQ(trace.mapping_error.size(), 31u) << "part " << k << ": 30 iterations run";
    EXPECT_LT(trace.mapping_error.back(), 1e-6)
        << "part " << k << ": still the similarity after 30 iterations";
  }
  for (const auto& pm : maps.parts) {
    const auto [mean, mx] = image_error(p, pm);
    EXPECT_LT(pm.stats.mapping_error_final, 2e-3) << "part " << pm.id << ": mapping error";
    EXPECT_LT(mean, 0.25 * h) << "part " << pm.id << ": mean image error (target edge lengths)";
    EXPECT_LT(mx, 1.5 * h) << "part " << pm.id << ": max image error";
    EXPECT_EQ(pm.stats.flipped + pm.stats.degenerate, 0) << "part " << pm.id << ": flips";
    // Images on real faces carry the global face and consistent barycentric coordinates.
    for (size_t i = 0; i < pm.vertices.size(); ++i) {
      const int f = pm.target_face[i];
      if (f < 0) continue;
      Eigen::Vector3d q = Eigen::Vector3d::Zero();
      for (int c = 0; c < 3; ++c) q += pm.bary[i][c] * p.target.V.row(p.target.F(f, c)).transpose();
      ASSERT_LT((q - pm.point.row(static_cast<Eigen::Index>(i)).transpose()).norm(), 1e-9)
          << "bary w.r.t. the global face's corners reproduces the image point";
    }
  }
}

TEST(Relax, DifferentTriangulationOfTheSameShape) {
  // Two meshings of the same capsule (the second rotated and scaled): the true map is the
  // similarity. The skeleton sees only the axial position, so the relaxation must lower the
  // mapping error and must not make the true image error worse.
  ShapeTransform tr;
  tr.rotation = random_rotation(3);
  tr.scale = 1.3;
  Problem p = make_problem(capsule(0.06).mesh, capsule(0.05).mesh, tr);
  const double h = mean_edge_length(p.target);
  RelaxOptions o0;
  o0.max_iterations = 0;
  PartMapSet m0 = run_relax(o0, p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  // The reweighting itself is checked with the mapping and stretch errors weighted about
  // equally (w_m = 1; the default 2.5 was chosen on real pairs after embed's twist search, and
  // on this capsule it stops at the embedding, which the checks below also accept).
  RelaxOptions balanced;
  balanced.mapping_weight = 1.0;
  PartMapSet maps =
      run_relax(balanced, p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  const PartMapSet def =
      run_relax(RelaxOptions(), p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  for (const auto& pm : def.parts) {
    const auto [mean0, mx0] = image_error(p, m0.parts[static_cast<size_t>(pm.id)]);
    const auto [mean, mx] = image_error(p, pm);
    EXPECT_LE(pm.stats.mapping_error_final, pm.stats.mapping_error_initial)
        << "part " << pm.id << ": defaults: the mapping error must not grow";
    EXPECT_LT(mean, 1.02 * mean0) << "part " << pm.id << ": defaults: mean image error grew";
    EXPECT_EQ(pm.stats.flipped + pm.stats.degenerate, 0) << "part " << pm.id << ": defaults: flips";
  }
  for (const auto& pm : maps.parts) {
    const auto [mean0, mx0] = image_error(p, m0.parts[static_cast<size_t>(pm.id)]);
    const auto [mean, mx] = image_error(p, pm);
    std::cerr << "part " << pm.id << ": " << pm.stats.iterations << " iterations ("
              << pm.stats.stop_reason << "), mapping error " << pm.stats.mapping_error_initial
              << " -> " << pm.stats.mapping_error_final << ", image error mean " << mean0 / h
              << " -> " << mean / h << ", max " << mx0 / h << " -> " << mx / h
              << " target edge lengths\n";
    EXPECT_LT(pm.stats.mapping_error_final, 0.8 * pm.stats.mapping_error_initial)
        << "part " << pm.id << ": the mapping error must go down";
    EXPECT_LT(mean, 1.02 * mean0) << "part " << pm.id << ": mean image error must not grow";
    EXPECT_LT(mx, 1.1 * mx0) << "part " << pm.id << ": max image error must not grow much";
    EXPECT_LT(mean, 2 * h) << "part " << pm.id << ": mean image error within 2 edge lengths";
    EXPECT_EQ(pm.stats.flipped + pm.stats.degenerate, 0) << "part " << pm.id << ": flips";
  }
}

TEST(Relax, PullsAMisalignedMapTowardTheSkeletonMatch) {
  // The source skeleton coordinate is shifted along the axis (a non-identity skeleton match):
  // the relaxation must move the images toward where the match says, lowering the mapping error.
  const Mesh& m = capsule().mesh;
  Problem p = make_problem(m, m, ShapeTransform());
  // The match moves every skeleton point x along the axis to f(x) (ends fixed, shift up to
  // 0.15 in the middle), the reverse direction by the inverse.
  auto f = [](double x) { return x + 0.15 * std::cos(0.5 * M_PI * x / 1.3); };
  for (auto& pt : p.match.source_to_target) {
    pt.point.x() = f(pt.point.x());
    pt.t = pt.point.x() + 1.3;
  }
  for (auto& pt : p.match.target_to_source) {  // the inverse, by bisection
    double lo = -2, hi = 2;
    for (int k = 0; k < 100; ++k) (f(0.5 * (lo + hi)) < pt.point.x() ? lo : hi) = 0.5 * (lo + hi);
    pt.point.x() = std::clamp(0.5 * (lo + hi), -1.3, 1.3);
    pt.t = pt.point.x() + 1.3;
  }
  std::vector<RelaxPartInput> in =
      prepare_relax(p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  RelaxOptions o;
  if (std::getenv("XPARAM_WS")) o.stretch_weight = std::atof(std::getenv("XPARAM_WS"));
  for (size_t k = 0; k < in.size(); ++k) {
    RelaxTrace trace;
    PartMap pm = relax_part(o, in[k], "part " + std::to_string(k), &trace);
    std::cerr << "part " << k << ": " << pm.stats.iterations << " iterations, mapping error "
              << pm.stats.mapping_error_initial << " -> " << pm.stats.mapping_error_final
              << ", L2 stretch " << pm.stats.stretch_initial << " -> " << pm.stats.stretch_final
              << "\n";
    EXPECT_LT(pm.stats.mapping_error_final, 0.8 * pm.stats.mapping_error_initial)
        << "part " << k << ": the relaxation must lower the mapping error";
    for (size_t it = 0; it < trace.flips.size(); ++it)
      ASSERT_EQ(trace.flips[it], 0) << "part " << k << ": flips after solve " << it;
  }
}

TEST(Relax, DeterministicAndRoundTrips) {
  const Mesh& m = capsule().mesh;
  Problem p = make_problem(m, m, ShapeTransform());
  RelaxOptions o;
  o.max_iterations = 15;
  o.threads = 2;
  PartMapSet a = run_relax(o, p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  o.threads = 1;
  PartMapSet b = run_relax(o, p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
  const std::string ja = format_json(partmap_to_json(a)), jb = format_json(partmap_to_json(b));
  EXPECT_EQ(ja, jb) << "the output must not depend on the thread count";
  PartMapSet back = partmap_from_json(parse_json_document(ja, "r.json", "partmap", 1), "r.json");
  ASSERT_EQ(back.parts.size(), a.parts.size()) << "round trip part count";
  for (size_t k = 0; k < a.parts.size(); ++k) {
    EXPECT_EQ(back.parts[k].vertices, a.parts[k].vertices) << "round trip vertices";
    EXPECT_EQ(back.parts[k].target_face, a.parts[k].target_face) << "round trip faces";
    EXPECT_LT((back.parts[k].uv - a.parts[k].uv).cwiseAbs().maxCoeff(), 1e-15) << "round trip uv";
    EXPECT_EQ(back.parts[k].stats.iterations, a.parts[k].stats.iterations) << "round trip stats";
  }
  EXPECT_EQ(format_json(partmap_to_json(back)), ja) << "re-serialised output differs";
  // Every solver gives the same map up to solver tolerance.
  for (const char* s : {"lu", "gmres-lu", "bicgstab-lu", "gmres-ldlt", "ldu"}) {
    o.solver = s;
    PartMapSet c = run_relax(o, p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
    for (size_t k = 0; k < a.parts.size(); ++k)
      EXPECT_LT((c.parts[k].uv - a.parts[k].uv).cwiseAbs().maxCoeff(), 1e-7)
          << s << ": part " << k << " differs from the default (" << RelaxOptions().solver << ")";
  }
}

TEST(Relax, RejectsMismatchedInputs) {
  const Mesh& m = capsule().mesh;
  Problem p = make_problem(m, m, ShapeTransform());
  {
    Embedding bad = p.emb;
    std::swap(bad.parts[0], bad.parts[1]);
    bad.parts[0].id = 0;
    bad.parts[1].id = 1;
    try {
      prepare_relax(p.seg, bad, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
      ADD_FAILURE() << "an embedding of other parts was accepted";
    } catch (const InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find("embed.json"), std::string::npos) << e.what();
    }
  }
  {
    Skeleton bad = p.ssk;
    bad.mesh_vertices += 1;
    EXPECT_THROW(prepare_relax(p.seg, p.emb, p.source, p.target, bad, p.tsk, p.match, kFiles),
                 InvalidInputError)
        << "a skeleton of another mesh must be refused";
  }
}

TEST(RelaxCli, RunsEndToEndAndChecksProvenance) {
  const std::string embed = xparam::testing::stage_binary("embed");
  const std::string relax = xparam::testing::stage_binary("relax");
  if (!std::ifstream(embed) || !std::ifstream(relax)) GTEST_SKIP() << "binaries not built";
  const std::string dir = xparam::testing::temp_dir("relax_cli");
  const Mesh& m = capsule().mesh;
  Problem p = make_problem(m, m, ShapeTransform());
  write_mesh(dir + "/s.off", p.source);
  write_mesh(dir + "/t.off", p.target);
  auto with_prov = [&](json doc, const std::vector<std::pair<std::string, std::string>>& inputs) {
    Provenance prov("test", json::object());
    for (const auto& [role, path] : inputs) prov.add_input(role, path);
    doc["provenance"] = prov.to_json();
    return doc;
  };
  write_json_document(dir + "/s.skel.json",
                      with_prov(skeleton_to_json(p.ssk), {{"mesh", dir + "/s.off"}}));
  write_json_document(dir + "/t.skel.json",
                      with_prov(skeleton_to_json(p.tsk), {{"mesh", dir + "/t.off"}}));
  write_json_document(dir + "/match.json", with_prov(skeleton_match_to_json(p.match),
                                                     {{"source_skeleton", dir + "/s.skel.json"},
                                                      {"target_skeleton", dir + "/t.skel.json"}}));
  write_json_document(dir + "/parts.json", with_prov(segmentation_to_json(p.seg),
                                                     {{"source_mesh", dir + "/s.off"},
                                                      {"target_mesh", dir + "/t.off"},
                                                      {"source_skeleton", dir + "/s.skel.json"},
                                                      {"target_skeleton", dir + "/t.skel.json"},
                                                      {"match", dir + "/match.json"}}));
  std::string out;
  const std::string meshes = " --source-mesh " + dir + "/s.off --target-mesh " + dir + "/t.off";
  ASSERT_EQ(xparam::testing::run_command(embed + " -q --parts " + dir + "/parts.json" + meshes +
                                             " --out " + dir + "/embed.json",
                                         &out),
            0)
      << out;
  const std::string relax_args = " --parts " + dir + "/parts.json --source-skel " + dir +
                                 "/s.skel.json --target-skel " + dir + "/t.skel.json --match " +
                                 dir + "/match.json" + meshes + " --max-iterations 10";
  ASSERT_EQ(xparam::testing::run_command(relax + " -q --embedding " + dir + "/embed.json" +
                                             relax_args + " --out " + dir + "/relaxed.json",
                                         &out),
            0)
      << out;
  json r = read_json_document(dir + "/relaxed.json", "partmap", 1);
  PartMapSet maps = partmap_from_json(r, dir + "/relaxed.json");
  EXPECT_EQ(maps.parts.size(), 2u) << "two part maps";
  EXPECT_EQ(provenance_input_hash(r, "embedding"), sha256_file(dir + "/embed.json"))
      << "embedding hash";
  // Byte-identical rerun.
  ASSERT_EQ(xparam::testing::run_command(relax + " -q --embedding " + dir + "/embed.json" +
                                             relax_args + " --out " + dir + "/relaxed2.json",
                                         &out),
            0)
      << out;
  std::ifstream f1(dir + "/relaxed.json"), f2(dir + "/relaxed2.json");
  std::string s1((std::istreambuf_iterator<char>(f1)), {}),
      s2((std::istreambuf_iterator<char>(f2)), {});
  EXPECT_EQ(s1, s2) << "reruns must be byte-identical";
  // An embedding made from another parts.json: exit 3 naming the embedding.
  Segmentation other = p.seg;
  std::swap(other.parts[0].matching_points, other.parts[1].matching_points);
  write_json_document(dir + "/parts2.json",
                      with_prov(segmentation_to_json(p.seg), {{"source_mesh", dir + "/s.off"}}));
  std::ofstream(dir + "/parts2.json", std::ios::app) << "\n";
  const int rc = xparam::testing::run_command(
      relax + " -q --embedding " + dir + "/embed.json --parts " + dir +
          "/parts2.json --source-skel " + dir + "/s.skel.json --target-skel " + dir +
          "/t.skel.json --match " + dir + "/match.json" + meshes + " --out " + dir +
          "/relaxed3.json",
      &out);
  EXPECT_EQ(rc, 3) << "an embedding of a different parts.json must give exit 3: " << out;
  EXPECT_NE(out.find("embed.json"), std::string::npos)
      << "the message names the embedding: " << out;
}

// Timing on larger capsules: XPARAM_BENCH_EDGE=0.02 (about 17k vertices) or 0.0075 (120k);
// the target is meshed with a 10% longer edge (a different triangulation, so the relaxation has
// work to do). XPARAM_BENCH_SOLVER picks one solver (default: all).
// Run with --gtest_also_run_disabled_tests --gtest_filter='*Bench*'.
TEST(Relax, DISABLED_Bench) {
  const char* e = std::getenv("XPARAM_BENCH_EDGE");
  const double edge = e ? std::atof(e) : 0.02;
  const char* sv = std::getenv("XPARAM_BENCH_SOLVER");
  Stopwatch sw;
  CapsuleOptions co;
  co.mesh.edge_length = edge;
  co.mesh.remesh_iterations = 3;
  SyntheticShape s = make_capsule(co);
  co.mesh.edge_length = 1.1 * edge;
  SyntheticShape t = make_capsule(co);
  std::cerr << "capsules: " << s.mesh.num_vertices() << " and " << t.mesh.num_vertices()
            << " vertices (" << sw.seconds() << " s)\n";
  Stopwatch se;
  Problem p = make_problem(s.mesh, t.mesh, ShapeTransform());
  std::cerr << "embed: " << se.seconds() << " s\n";
  for (std::string solver : {"lu", "gmres-lu", "bicgstab-lu", "gmres-ldlt", "ldu", "gmres-ldu"}) {
    if (sv && solver != sv) continue;
    RelaxOptions o;
    o.solver = solver;
    Stopwatch tt;
    PartMapSet maps = run_relax(o, p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
    const double total = tt.seconds();
    std::cerr << solver << ": relax " << total << " s wall;";
    for (const auto& pm : maps.parts)
      std::cerr << " part " << pm.id << " " << pm.stats.iterations << " it";
    std::cerr << "\n";
    std::vector<RelaxPartInput> in =
        prepare_relax(p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
    RelaxTrace tr;
    relax_part(o, in[0], "part 0", &tr);
    std::cerr << "  part 0 (" << in[0].source.num_vertices() << " + " << in[0].target.num_vertices()
              << " vertices) alone: " << tr.seconds_total << " s, solve " << tr.seconds_solve
              << " s, locate " << tr.seconds_locate << " s, " << tr.factorizations
              << " factorizations, " << tr.solver_iterations << " Krylov steps\n";
  }
}

// The study behind the defaults of `step`, `patience` and `relax_target` (relax.h): accuracy of
// the map between two meshings of a capsule against the number of iterations.
TEST(Relax, DISABLED_StepStudy) {
  ShapeTransform tr;
  tr.rotation = random_rotation(3);
  tr.scale = 1.3;
  Problem p = make_problem(capsule(0.06).mesh, capsule(0.05).mesh, tr);
  const double h = mean_edge_length(p.target);
  for (bool both : {true, false})
    for (double step : {0.1, 0.25, 0.5})
      for (int its : {0, 5, 10, 20, 100}) {
        RelaxOptions o;
        o.relax_target = both;
        o.step = step;
        o.max_iterations = its;
        o.patience = 1000;
        PartMapSet maps =
            run_relax(o, p.seg, p.emb, p.source, p.target, p.ssk, p.tsk, p.match, kFiles);
        std::cerr << (both ? "both" : "one ") << " step " << step << " its " << its << " best "
                  << maps.parts[0].stats.best_iteration << "/"
                  << maps.parts[1].stats.best_iteration;
        for (const auto& pm : maps.parts) {
          const auto [mean, mx] = image_error(p, pm);
          std::cerr << " | em " << pm.stats.mapping_error_final << " img " << mean / h << " max "
                    << mx / h;
        }
        std::cerr << "\n";
      }
}
