#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "common/aabb_tree.h"
#include "common/barycentric.h"
#include "common/log.h"

#include "test_support.h"

using namespace xparam;
using xparam::testing::icosphere;

namespace {


ClosestPoint brute_force(const Mesh& m, const Eigen::Vector3d& q) {
  ClosestPoint best;
  best.sq_distance = std::numeric_limits<double>::infinity();
  for (int f = 0; f < m.num_faces(); ++f) {
    Eigen::Vector3d b;
    const Eigen::Vector3d p =
        closest_point_on_triangle(q, m.V.row(m.F(f, 0)).transpose(), m.V.row(m.F(f, 1)).transpose(),
                                  m.V.row(m.F(f, 2)).transpose(), &b);
    const double d = (p - q).squaredNorm();
    if (d < best.sq_distance) {
      best.sq_distance = d;
      best.face = f;
      best.point = p;
      best.bary = b;
    }
  }
  return best;
}

Eigen::MatrixXd random_queries(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd Q(n, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d d(u(rng), u(rng), u(rng));
    d.normalize();
    const double r = i % 3 == 0   ? 0.5 + 0.5 * std::abs(u(rng))   // inside
                     : i % 3 == 1 ? 1.0 + 0.05 * u(rng)            // near the surface
                                  : 1.0 + 3.0 * std::abs(u(rng));  // outside, far
    Q.row(i) = r * d.transpose();
  }
  return Q;
}

}  // namespace

TEST(Barycentric, ClosestPointOnTriangleRegions) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  Eigen::Vector3d bary;
  Eigen::Vector3d p = closest_point_on_triangle(Eigen::Vector3d(0.2, 0.3, 5), a, b, c, &bary);
  EXPECT_TRUE(p.isApprox(Eigen::Vector3d(0.2, 0.3, 0)))
      << "interior: orthogonal projection " << p.transpose();
  EXPECT_TRUE(bary.isApprox(Eigen::Vector3d(0.5, 0.2, 0.3)))
      << "interior barycentrics " << bary.transpose();
  p = closest_point_on_triangle(Eigen::Vector3d(-1, -1, 1), a, b, c, &bary);
  EXPECT_TRUE(p.isApprox(a)) << "vertex region of a";
  EXPECT_EQ(bary, Eigen::Vector3d(1, 0, 0)) << "vertex region barycentrics";
  p = closest_point_on_triangle(Eigen::Vector3d(1, 1, 0), a, b, c, &bary);
  EXPECT_TRUE(p.isApprox(Eigen::Vector3d(0.5, 0.5, 0))) << "edge b-c region " << p.transpose();
  EXPECT_NEAR(bary[0], 0.0, 1e-15) << "edge b-c: no weight on a";
  // Degenerate (collinear) triangle: closest point on its edges.
  p = closest_point_on_triangle(Eigen::Vector3d(0.5, 1, 0), a, b, Eigen::Vector3d(2, 0, 0), &bary);
  EXPECT_TRUE(p.isApprox(Eigen::Vector3d(0.5, 0, 0))) << "degenerate triangle " << p.transpose();
  EXPECT_TRUE(bary.allFinite()) << "degenerate triangle barycentrics finite";
  EXPECT_NEAR(bary.sum(), 1.0, 1e-12) << "degenerate triangle barycentrics sum";
  const Eigen::Vector3d w = barycentric_coordinates(Eigen::Vector3d(0.25, 0.25, 3), a, b, c);
  EXPECT_TRUE(w.isApprox(Eigen::Vector3d(0.5, 0.25, 0.25)))
      << "barycentric coordinates " << w.transpose();
}

TEST(AabbTree, ClosestPointEqualsBruteForce) {
  const Mesh m = icosphere(3, 1.0, 0.05);  // 1280 faces
  const AabbTree tree(m);
  ASSERT_EQ(tree.num_faces(), m.num_faces()) << "tree over every face";
  const Eigen::MatrixXd Q = random_queries(600, 3);
  for (int i = 0; i < Q.rows(); ++i) {
    const Eigen::Vector3d q = Q.row(i).transpose();
    const ClosestPoint bf = brute_force(m, q);
    const ClosestPoint cp = tree.closest_point(q);
    ASSERT_GE(cp.face, 0) << "query " << i << " found no face";
    EXPECT_NEAR(cp.sq_distance, bf.sq_distance, 1e-12 * (1 + bf.sq_distance))
        << "query " << i << " at " << q.transpose() << ": tree face " << cp.face
        << ", brute-force face " << bf.face;
    EXPECT_LT((cp.point - bf.point).norm(), 1e-7) << "query " << i << ": closest points differ";
    const Eigen::Vector3d rebuilt = cp.bary[0] * m.V.row(m.F(cp.face, 0)).transpose() +
                                    cp.bary[1] * m.V.row(m.F(cp.face, 1)).transpose() +
                                    cp.bary[2] * m.V.row(m.F(cp.face, 2)).transpose();
    EXPECT_LT((rebuilt - cp.point).norm(), 1e-12)
        << "query " << i << ": bary does not give the point";
    EXPECT_NEAR(cp.bary.sum(), 1.0, 1e-12) << "query " << i << ": bary sum";
    EXPECT_GE(cp.bary.minCoeff(), 0.0) << "query " << i << ": negative bary";
    EXPECT_NEAR(cp.sq_distance, (q - cp.point).squaredNorm(), 1e-12)
        << "query " << i << ": distance";
  }
}

TEST(AabbTree, BatchWarmStartAndThreadsGiveTheSameAnswer) {
  const Mesh m = icosphere(4, 1.0, 0.02);
  const AabbTree tree(m);
  const Eigen::MatrixXd Q = random_queries(3000, 5);
  const std::vector<ClosestPoint> one = tree.closest_points(Q, 1);
  const std::vector<ClosestPoint> many = tree.closest_points(Q, 4);
  for (int i = 0; i < Q.rows(); ++i) {
    const ClosestPoint cold = tree.closest_point(Q.row(i).transpose());
    const ClosestPoint warm = tree.closest_point(Q.row(i).transpose(), (i * 37) % m.num_faces());
    EXPECT_EQ(cold.face, one[static_cast<size_t>(i)].face) << "query " << i << ": batch differs";
    EXPECT_EQ(cold.face, many[static_cast<size_t>(i)].face) << "query " << i << ": threads differ";
    EXPECT_EQ(cold.face, warm.face) << "query " << i << ": warm start differs";
    EXPECT_EQ(cold.sq_distance, warm.sq_distance) << "query " << i << ": warm start distance";
  }
}

TEST(AabbTree, TwentyThousandQueriesOnTwentyThousandFacesAreFast) {
  const Mesh m = icosphere(5, 1.0, 0.01);  // 20480 faces
  Stopwatch build;
  const AabbTree tree(m);
  const double tb = build.seconds();
  // Random points in the shell 0.8 < r < 1.5 (deep inside a sphere every face is almost
  // equally far, which defeats any pruning).
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd Q(20000, 3);
  for (int i = 0; i < Q.rows(); ++i)
    Q.row(i) =
        (1.15 + 0.35 * u(rng)) * Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized().transpose();
  Stopwatch sq;
  const std::vector<ClosestPoint> r = tree.closest_points(Q, 1);
  const double tq = sq.seconds();
  // Points near the surface (the final pipeline stage's case).
  Eigen::MatrixXd N = m.V.topRows(std::min<int>(20000, m.num_vertices())) * 1.001;
  Stopwatch sn;
  const std::vector<ClosestPoint> rn = tree.closest_points(N, 1);
  const double tn = sn.seconds();
  std::printf(
      "AABB_TIMING build %.1f ms (%d faces); 20000 queries in a shell %.1f ms; %d near-surface "
      "queries %.1f ms (one thread)\n",
      1e3 * tb, m.num_faces(), 1e3 * tq, static_cast<int>(N.rows()), 1e3 * tn);
  EXPECT_EQ(r.size(), 20000u) << "one answer per query";
  EXPECT_LT(tq, 2.0) << "20k queries should take milliseconds, not seconds";
  EXPECT_LT(tn, 1.0) << "near-surface queries should take milliseconds";
}

TEST(AabbTree, EmptyTree) {
  const AabbTree tree;
  EXPECT_TRUE(tree.empty()) << "default tree is empty";
  EXPECT_EQ(tree.closest_point(Eigen::Vector3d::Zero()).face, -1) << "empty tree: no face";
}
