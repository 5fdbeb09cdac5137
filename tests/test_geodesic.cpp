#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "common/geodesic_distance.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "test_support.h"

using namespace xparam;
using xparam::testing::icosphere;

namespace {


double great_circle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

struct ErrorStats {
  double mean_rel = 0, max_rel = 0, max_abs = 0;
  int n = 0;
};

// Errors of `d` (per vertex) against great-circle distances from `src`, over vertices whose
// true distance lies in [lo, hi].
ErrorStats compare(const Mesh& m, const Eigen::VectorXd& d, const Eigen::Vector3d& src, double lo,
                   double hi) {
  ErrorStats s;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double g = great_circle(src, m.V.row(v).transpose());
    if (g < lo || g > hi || !std::isfinite(d[v])) continue;
    const double abs_err = std::abs(d[v] - g);
    s.max_abs = std::max(s.max_abs, abs_err);
    if (g > 0) {
      s.mean_rel += abs_err / g;
      s.max_rel = std::max(s.max_rel, abs_err / g);
    }
    ++s.n;
  }
  if (s.n) s.mean_rel /= s.n;
  return s;
}

}  // namespace

TEST(Geodesic, HeatMethodOnSphereMatchesGreatCircle) {
  const Mesh m = icosphere(5);
  Stopwatch sw;
  GeodesicDistance geo(m);
  const double t_factor = sw.seconds();
  const double h = geo.mean_edge_length();
  // Vertex sources.
  double mean_rel = 0, max_rel = 0, max_abs = 0;
  const int sources[] = {0, 17, 500, 4000, 10000};
  Stopwatch sq;
  for (int s : sources) {
    const Eigen::VectorXd d = geo.heat_distances(geo.vertex_point(s));
    ASSERT_EQ(d.size(), m.num_vertices()) << "one distance per vertex";
    EXPECT_LT(d[s], 0.5 * h) << "distance at the source vertex " << s << " (smoothed over h)";
    const ErrorStats far = compare(m, d, m.V.row(s).transpose(), 10 * h, 10.0);
    const ErrorStats all = compare(m, d, m.V.row(s).transpose(), 0.0, 10.0);
    mean_rel = std::max(mean_rel, far.mean_rel);
    max_rel = std::max(max_rel, far.max_rel);
    max_abs = std::max(max_abs, all.max_abs);
  }
  const double t_query = sq.seconds() / 5;
  std::printf(
      "GEODESIC_ACCURACY heat vertex-source (V=%d h=%.4f): far (>=10h) rel mean %.3f%% max "
      "%.3f%%, abs max %.3f h; factorise %.3f s, query %.4f s\n",
      m.num_vertices(), h, 100 * mean_rel, 100 * max_rel, max_abs / h, t_factor, t_query);
  EXPECT_LT(mean_rel, 0.01) << "heat method mean relative error beyond 10 h";
  EXPECT_LT(max_rel, 0.03) << "heat method max relative error beyond 10 h";
  EXPECT_LT(max_abs, 0.6 * h) << "heat method max absolute error (in mean edge lengths)";

  // A point source inside a face.
  SurfacePoint p;
  p.face = 1234;
  p.bary = Eigen::Vector3d(0.2, 0.5, 0.3);
  const Eigen::Vector3d ps = geo.position(p).normalized();
  const ErrorStats far = compare(m, geo.heat_distances(p), ps, 10 * h, 10.0);
  std::printf("GEODESIC_ACCURACY heat point-source: far rel mean %.3f%% max %.3f%%\n",
              100 * far.mean_rel, 100 * far.max_rel);
  EXPECT_LT(far.mean_rel, 0.01) << "heat method (point source) mean relative error";
  EXPECT_LT(far.max_rel, 0.03) << "heat method (point source) max relative error";
}

TEST(Geodesic, HeatMethodOnIrregularSphere) {
  // Vertices jittered along the sphere: many obtuse triangles (negative cotangent weights). The
  // heat method must stay accurate (it runs on the intrinsic Delaunay triangulation; with the
  // extrinsic cotangent Laplacian the far-field heat drowns in round-off).
  Mesh m = icosphere(5);
  const double h0 = GeodesicDistance(icosphere(3)).mean_edge_length() / 4;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int v = 0; v < m.num_vertices(); ++v) {
    const Eigen::Vector3d p = m.V.row(v).transpose();
    const Eigen::Vector3d d(u(rng), u(rng), u(rng));
    m.V.row(v) = (p + 0.3 * h0 * (d - d.dot(p) * p)).normalized().transpose();
  }
  GeodesicDistance geo(m);
  const double h = geo.mean_edge_length();
  double mean_rel = 0, max_rel = 0, below_chord = 0;
  for (int s : {0, 17, 500, 4000, 10000}) {
    const Eigen::VectorXd d = geo.heat_distances(geo.vertex_point(s));
    const ErrorStats e = compare(m, d, m.V.row(s).transpose(), 10 * h, 10.0);
    mean_rel = std::max(mean_rel, e.mean_rel);
    max_rel = std::max(max_rel, e.max_rel);
    for (int v = 0; v < m.num_vertices(); ++v) {
      const double chord = (m.V.row(v) - m.V.row(s)).norm();
      if (chord > 10 * h) below_chord = std::max(below_chord, (chord - d[v]) / chord);
    }
  }
  std::printf(
      "GEODESIC_ACCURACY heat on jittered sphere (%d intrinsic flips): far (>=10h) rel mean "
      "%.3f%% max %.3f%%; worst shortfall below the chord %.3f%%\n",
      geo.intrinsic_flips(), 100 * mean_rel, 100 * max_rel, 100 * below_chord);
  EXPECT_GT(geo.intrinsic_flips(), 500) << "test set-up: the jittered mesh is not Delaunay";
  EXPECT_LT(mean_rel, 0.015) << "heat method mean relative error on an irregular mesh";
  EXPECT_LT(max_rel, 0.06) << "heat method max relative error on an irregular mesh";
  EXPECT_LT(below_chord, 0.01) << "geodesic distances must not fall below the straight line";
}

TEST(Geodesic, HeatMethodOnRealMeshAgreesWithSteinerGraph) {
  // tosca_5k/cat0 (LRVD remesh): 15 % of its cotangent weights are negative. With the extrinsic
  // Laplacian the heat method gave distances 25-30 % below the Euclidean ones beyond ~20 h.
  const std::string path = xparam::testing::shared_data("tosca_5k/cat0.off");
  if (path.empty()) GTEST_SKIP() << "shared data tosca_5k/cat0.off not present";
  const LoadedMesh lm = load_mesh(path);
  const Mesh& m = lm.mesh;
  GeodesicDistance geo(m);
  const double h = geo.mean_edge_length();
  std::vector<double> rel;
  double below_chord = 0;
  for (int s : {17, 1200, 2500, 3700, 4900}) {
    const Eigen::VectorXd d = geo.heat_distances(geo.vertex_point(s));
    const Eigen::VectorXd ref = geo.steiner_distances(geo.vertex_point(s), 40 * h);
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (ref[v] >= 12 * h && ref[v] <= 40 * h) rel.push_back(std::abs(d[v] - ref[v]) / ref[v]);
      const double chord = (m.V.row(v) - m.V.row(s)).norm();
      if (chord > 10 * h) below_chord = std::max(below_chord, (chord - d[v]) / chord);
    }
  }
  std::sort(rel.begin(), rel.end());
  const double median = rel[rel.size() / 2], p99 = rel[rel.size() * 99 / 100];
  std::printf(
      "GEODESIC_ACCURACY heat vs Steiner on tosca_5k/cat0 (12-40 h): |rel| median %.2f%% "
      "p99 %.2f%%; worst shortfall below the chord %.2f%%\n",
      100 * median, 100 * p99, 100 * below_chord);
  EXPECT_LT(median, 0.03) << "heat vs Steiner median relative difference";
  EXPECT_LT(p99, 0.12) << "heat vs Steiner 99th percentile relative difference";
  EXPECT_LT(below_chord, 0.05) << "heat distances below the straight-line distance (was 25 %)";
}

TEST(Geodesic, SteinerGraphOnSphereMatchesGreatCircle) {
  const Mesh m = icosphere(5);
  for (int ks : {2, 4, 6}) {
    GeodesicOptions o;
    o.steiner_points = ks;
    GeodesicDistance geo(m, o);
    const double h = geo.mean_edge_length();
    double mean_rel = 0, max_rel = 0, max_abs = 0;
    Stopwatch sw;
    for (int s : {0, 17, 500, 4000, 10000}) {
      const Eigen::VectorXd d = geo.steiner_distances(geo.vertex_point(s), 20 * h);
      const ErrorStats e = compare(m, d, m.V.row(s).transpose(), 0.0, 19 * h);
      mean_rel = std::max(mean_rel, e.mean_rel);
      max_rel = std::max(max_rel, e.max_rel);
      max_abs = std::max(max_abs, e.max_abs);
    }
    std::printf(
        "GEODESIC_ACCURACY steiner k=%d, distances <= 19 h: rel mean %.3f%% max %.3f%%, abs "
        "max %.4f h; %.4f s per 20 h search\n",
        ks, 100 * mean_rel, 100 * max_rel, max_abs / h, sw.seconds() / 5);
    if (ks == 4) {
      EXPECT_LT(mean_rel, 0.01) << "Steiner graph (4 points an edge) mean relative error";
      EXPECT_LT(max_rel, 0.03) << "Steiner graph (4 points an edge) max relative error";
    }
  }
}

TEST(Geodesic, PairDistancesHybridOnSphere) {
  const Mesh m = icosphere(5);
  GeodesicDistance geo(m);
  const double h = geo.mean_edge_length();
  std::mt19937_64 rng(7);
  std::vector<std::pair<SurfacePoint, SurfacePoint>> pairs;
  auto random_point = [&]() {
    SurfacePoint p;
    p.face = static_cast<int>(rng() % static_cast<uint64_t>(m.num_faces()));
    double a = (rng() % 1000) / 1000.0, b = (rng() % 1000) / 1000.0;
    if (a + b > 1) a = 1 - a, b = 1 - b;
    p.bary = Eigen::Vector3d(1 - a - b, a, b);
    return p;
  };
  // Near pairs (a few edge lengths) and far pairs (random).
  for (int i = 0; i < 200; ++i) {
    SurfacePoint a = random_point();
    SurfacePoint b = a;
    // Walk to a nearby face: random point of a face sharing a vertex.
    const int v = m.F(a.face, 0);
    for (int f = 0; f < m.num_faces(); ++f)
      if ((m.F.row(f).array() == v).any() && rng() % 3 == 0) {
        b = random_point();
        b.face = f;
        break;
      }
    pairs.push_back({a, b});
  }
  for (int i = 0; i < 100; ++i) pairs.push_back({random_point(), random_point()});
  GeodesicStats stats;
  Stopwatch sw;
  const std::vector<double> d = geo.pair_distances(pairs, &stats);
  const double secs = sw.seconds();
  double max_rel = 0, max_abs_near = 0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const Eigen::Vector3d a = geo.position(pairs[k].first).normalized();
    const Eigen::Vector3d b = geo.position(pairs[k].second).normalized();
    const double g = great_circle(a, b);
    if (g > 2 * h)
      max_rel = std::max(max_rel, std::abs(d[k] - g) / g);
    else
      max_abs_near = std::max(max_abs_near, std::abs(d[k] - g));
  }
  std::printf(
      "GEODESIC_ACCURACY hybrid: %d pairs (%d steiner, %d heat in %d solves) in %.3f s; rel "
      "max %.3f%% (pairs > 2h), abs max %.4f h (pairs <= 2h)\n",
      stats.pairs, stats.steiner_pairs, stats.heat_pairs, stats.heat_solves, secs, 100 * max_rel,
      max_abs_near / h);
  EXPECT_EQ(stats.pairs, 300) << "all pairs answered";
  EXPECT_GT(stats.steiner_pairs, 150) << "near pairs should use the Steiner graph";
  EXPECT_GT(stats.heat_solves, 50) << "far pairs should use the heat method";
  EXPECT_LT(max_rel, 0.03) << "hybrid relative error";
  EXPECT_LT(max_abs_near, 0.05 * h) << "hybrid absolute error for near pairs";
  // Same input, same output (threads do not change the result).
  GeodesicOptions one;
  one.threads = 1;
  GeodesicDistance geo1(m, one);
  EXPECT_EQ(geo1.pair_distances(pairs), d) << "results depend on the thread count";
}

TEST(Geodesic, SameFaceAndSamePoint) {
  const Mesh m = icosphere(2);
  GeodesicDistance geo(m);
  SurfacePoint a, b;
  a.face = b.face = 3;
  a.bary = Eigen::Vector3d(0.6, 0.2, 0.2);
  b.bary = Eigen::Vector3d(0.1, 0.1, 0.8);
  EXPECT_NEAR(geo.steiner_distance(a, b, 1.0), (geo.position(a) - geo.position(b)).norm(), 1e-12)
      << "inside one face the geodesic is the straight segment";
  EXPECT_EQ(geo.steiner_distance(a, a, 1.0), 0.0) << "distance of a point to itself";
  EXPECT_TRUE(std::isinf(geo.steiner_distance(a, b, 1e-9))) << "beyond max_distance: +infinity";
}
