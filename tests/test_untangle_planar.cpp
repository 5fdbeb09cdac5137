// untangle_planar: scrambled planar grids with fixed boundaries come out fold-free; configurations
// without a fold-free solution are reported, not hidden; untangled inputs are left alone.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/errors.h"
#include "common/triangle_frame.h"
#include "common/untangle_planar.h"

using namespace xparam;

namespace {

struct Grid {
  std::vector<Eigen::Vector2d> P;  // free vertices first
  std::vector<std::array<int, 3>> tris;
  std::vector<Eigen::Matrix2d> ref;
  int num_free = 0;
};

// n by n grid of the unit square, interior vertices first; `warp` maps the rest positions (the
// fixed boundary keeps the warped position); references are the unwarped triangles.
template <class Warp>
Grid make_grid(int n, Warp warp) {
  Grid g;
  std::vector<int> slot((n + 1) * (n + 1));
  std::vector<Eigen::Vector2d> rest((n + 1) * (n + 1));
  int next = 0;
  for (int pass = 0; pass < 2; ++pass)
    for (int y = 0; y <= n; ++y)
      for (int x = 0; x <= n; ++x) {
        const bool boundary = x == 0 || y == 0 || x == n || y == n;
        if (boundary != (pass == 1)) continue;
        slot[y * (n + 1) + x] = next++;
        rest[slot[y * (n + 1) + x]] = Eigen::Vector2d(double(x) / n, double(y) / n);
        if (pass == 0) ++g.num_free;
      }
  g.P.resize(rest.size());
  for (size_t i = 0; i < rest.size(); ++i) g.P[i] = warp(rest[i]);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int a = slot[y * (n + 1) + x], b = slot[y * (n + 1) + x + 1],
                c = slot[(y + 1) * (n + 1) + x + 1], d = slot[(y + 1) * (n + 1) + x];
      g.tris.push_back({a, b, c});
      g.tris.push_back({a, c, d});
    }
  for (const auto& t : g.tris)
    g.ref.push_back(triangle_frame(Eigen::Vector3d(rest[t[0]].x(), rest[t[0]].y(), 0),
                                   Eigen::Vector3d(rest[t[1]].x(), rest[t[1]].y(), 0),
                                   Eigen::Vector3d(rest[t[2]].x(), rest[t[2]].y(), 0)));
  return g;
}

int inverted(const Grid& g) {
  int n = 0;
  for (const auto& t : g.tris) {
    const Eigen::Vector2d u = g.P[t[1]] - g.P[t[0]], v = g.P[t[2]] - g.P[t[0]];
    if (!(u.x() * v.y() - u.y() * v.x() > 0)) ++n;
  }
  return n;
}

}  // namespace

TEST(UntanglePlanar, ScrambledInteriorOfASquareComesOutFoldFree) {
  Grid g = make_grid(12, [](const Eigen::Vector2d& p) { return p; });
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < g.num_free; ++i) g.P[i] = Eigen::Vector2d(u(rng), u(rng));
  const int before = inverted(g);
  ASSERT_GT(before, 50) << "the scramble must tangle the grid";
  const PlanarUntangleResult r =
      untangle_planar(PlanarUntangleOptions(), g.tris, g.ref, g.num_free, g.P);
  EXPECT_TRUE(r.untangled) << "inverted after: " << r.inverted_after << " of " << before
                           << ", min det " << r.min_det_after;
  EXPECT_EQ(inverted(g), 0) << "the returned positions must be fold-free";
  EXPECT_EQ(r.inverted_before, before) << "the count before";
  for (int i = g.num_free; i < static_cast<int>(g.P.size()); ++i) {
    const Eigen::Vector2d p = g.P[i];
    const bool on_boundary = std::abs(p.x()) < 1e-15 || std::abs(p.y()) < 1e-15 ||
                             std::abs(p.x() - 1) < 1e-15 || std::abs(p.y() - 1) < 1e-15;
    EXPECT_TRUE(on_boundary) << "fixed vertex " << i << " moved to " << p.transpose();
  }
}

TEST(UntanglePlanar, NonConvexFixedBoundary) {
  // The square bent into a C (a non-convex boundary: Tutte's theorem does not apply), the
  // interior collapsed onto one point.
  auto bend = [](const Eigen::Vector2d& p) {
    const double a = -2.2 + 4.4 * p.x(), r = 1.6 - 0.6 * p.y();  // orientation kept
    return Eigen::Vector2d(r * std::cos(a), r * std::sin(a));
  };
  Grid g = make_grid(10, bend);
  for (int i = 0; i < g.num_free; ++i) g.P[i] = Eigen::Vector2d(0.9, 0.3 + 1e-3 * i);
  ASSERT_GT(inverted(g), 0) << "the collapsed interior must be tangled";
  const PlanarUntangleResult r =
      untangle_planar(PlanarUntangleOptions(), g.tris, g.ref, g.num_free, g.P);
  EXPECT_TRUE(r.untangled) << "inverted after: " << r.inverted_after;
  EXPECT_EQ(inverted(g), 0) << "fold-free in a non-convex domain";
}

TEST(UntanglePlanar, ImpossibleConfigurationIsReported) {
  // One free vertex whose fixed ring is a U (counter-clockwise): seeing both arms needs x > 2
  // and x < 1 at once, so the ring has an empty kernel and no placement is fold-free.
  Grid g;
  g.P = {{1.5, 0.5}, {0, 0}, {3, 0}, {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}};
  g.num_free = 1;
  for (int k = 1; k <= 8; ++k) g.tris.push_back({0, k, k % 8 + 1});
  for (size_t t = 0; t < g.tris.size(); ++t)
    g.ref.push_back(triangle_frame(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                   Eigen::Vector3d(0.5, 0.8, 0)));
  const PlanarUntangleResult r = untangle_planar(PlanarUntangleOptions(), g.tris, g.ref, 1, g.P);
  EXPECT_FALSE(r.untangled) << "no fold-free placement exists";
  EXPECT_FALSE(r.boundary_tangled) << "the U ring is simple: the minimisation itself must fail";
  EXPECT_GT(r.outer_iterations, 0) << "the minimisation must have been tried";
  EXPECT_GT(r.inverted_after, 0) << "the remaining inversions are counted";
  EXPECT_TRUE(std::isfinite(g.P[0].x()) && std::isfinite(g.P[0].y())) << "finite result";
}

TEST(UntanglePlanar, CrossingFixedRingIsDetectedWithoutIterating) {
  // One free vertex inside a fixed ring that crosses itself (a bow tie): no placement can be
  // fold-free, and the boundary test says so before any iteration.
  Grid g;
  g.P = {{0.5, 0.5}, {0, 0}, {1, 0}, {0, 1}, {1, 1}};
  g.num_free = 1;
  for (int k = 1; k <= 4; ++k) g.tris.push_back({0, k, k % 4 + 1});
  for (size_t t = 0; t < g.tris.size(); ++t)
    g.ref.push_back(triangle_frame(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                   Eigen::Vector3d(0.5, 0.8, 0)));
  const std::vector<Eigen::Vector2d> before = g.P;
  const PlanarUntangleResult r = untangle_planar(PlanarUntangleOptions(), g.tris, g.ref, 1, g.P);
  EXPECT_TRUE(r.boundary_tangled) << "the ring (0,0) (1,0) (0,1) (1,1) crosses itself";
  EXPECT_FALSE(r.untangled) << "no fold-free placement exists";
  EXPECT_EQ(r.outer_iterations, 0) << "nothing to iterate on";
  EXPECT_EQ(g.P, before) << "positions must not change";
}

TEST(UntanglePlanar, FoldFreeInputIsLeftAlone) {
  Grid g = make_grid(6, [](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(p.x() + 0.1 * p.y() * p.y(), p.y());
  });
  const std::vector<Eigen::Vector2d> before = g.P;
  const PlanarUntangleResult r =
      untangle_planar(PlanarUntangleOptions(), g.tris, g.ref, g.num_free, g.P);
  EXPECT_TRUE(r.untangled) << "already fold-free";
  EXPECT_EQ(r.outer_iterations, 0) << "nothing to do";
  EXPECT_EQ(g.P, before) << "positions must not change";
}

TEST(UntanglePlanar, RejectsInvalidArguments) {
  Grid g = make_grid(3, [](const Eigen::Vector2d& p) { return p; });
  std::vector<Eigen::Matrix2d> bad = g.ref;
  bad[0] = Eigen::Matrix2d::Zero();
  EXPECT_THROW(untangle_planar(PlanarUntangleOptions(), g.tris, bad, g.num_free, g.P),
               AlgorithmError)
      << "a degenerate reference";
  bad.pop_back();
  EXPECT_THROW(untangle_planar(PlanarUntangleOptions(), g.tris, bad, g.num_free, g.P),
               AlgorithmError)
      << "one reference per triangle";
  std::vector<std::array<int, 3>> tris = g.tris;
  tris[0][0] = 99;
  EXPECT_THROW(untangle_planar(PlanarUntangleOptions(), tris, g.ref, g.num_free, g.P),
               AlgorithmError)
      << "a corner out of range";
}
