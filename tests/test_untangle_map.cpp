// untangle_map / map_orientation: the flip test agrees with analytic cases, and untangling
// removes folds planted into an identity map without disturbing the map elsewhere.
#include <gtest/gtest.h>

#include <algorithm>

#include "common/aabb_tree.h"
#include "common/errors.h"
#include "common/map_orientation.h"
#include "common/synthetic_shapes.h"
#include "common/untangle_in_charts.h"
#include "common/untangle_map.h"

using namespace xparam;

namespace {

std::vector<ClosestPoint> identity_images(const Mesh& m, const AabbTree& tree) {
  std::vector<ClosestPoint> img(static_cast<size_t>(m.num_vertices()));
  for (int v = 0; v < m.num_vertices(); ++v)
    img[static_cast<size_t>(v)] = tree.closest_point(m.V.row(v).transpose());
  return img;
}

// The identity map of the test capsule onto itself, with the tree and face normals the
// untangling needs (m, tree, n, img: bind them with a structured binding).
struct CapsuleIdentity {
  Mesh m = make_capsule().mesh;
  AabbTree tree{m};
  Eigen::MatrixXd n = face_unit_normals(m);
  std::vector<ClosestPoint> img = identity_images(m, tree);
};

// Mirrors the images of the vertices within 3 mean edges of the capsule's middle across the
// plane through that point normal to a tangent direction: the patch's triangles all invert and
// its rim tears. Returns the patch's vertex count; *pc, *edge, *r: its centre, the mean edge and
// its radius.
int mirror_patch(const Mesh& m, const AabbTree& tree, const Eigen::MatrixXd& n,
                 std::vector<ClosestPoint>& img, Eigen::Vector3d* pc_out, double* edge_out,
                 double* r_out) {
  // The vertex nearest the capsule's middle, and the patch of vertices within radius r of it.
  const Eigen::Vector3d lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
  const Eigen::Vector3d mid = 0.5 * (lo + hi) + Eigen::Vector3d(0, 0, 0.5 * (hi.z() - lo.z()));
  int c = 0;
  for (int v = 1; v < m.num_vertices(); ++v)
    if ((m.V.row(v).transpose() - mid).norm() < (m.V.row(c).transpose() - mid).norm()) c = v;
  double edge = 0;
  for (int f = 0; f < m.num_faces(); ++f) edge += (m.V.row(m.F(f, 0)) - m.V.row(m.F(f, 1))).norm();
  edge /= m.num_faces();
  const Eigen::Vector3d pc = m.V.row(c).transpose();
  const double r = 3.0 * edge;
  // Mirror the patch's images across the plane through pc normal to a tangent direction.
  const Eigen::Vector3d normal = n.row(img[static_cast<size_t>(c)].face).transpose();
  const Eigen::Vector3d t =
      normal.cross(Eigen::Vector3d(0, 1, 0)).norm() > 0.5
          ? Eigen::Vector3d(normal.cross(Eigen::Vector3d(0, 1, 0)).normalized())
          : Eigen::Vector3d(normal.cross(Eigen::Vector3d(1, 0, 0)).normalized());
  int patch = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const Eigen::Vector3d p = m.V.row(v).transpose();
    if ((p - pc).norm() > r) continue;
    img[static_cast<size_t>(v)] = tree.closest_point(p - 2.0 * (p - pc).dot(t) * t);
    ++patch;
  }
  *pc_out = pc;
  *edge_out = edge;
  *r_out = r;
  return patch;
}

// mirror_patch on the fixture's identity map; returns the patch's vertex count.
int mirror_patch(CapsuleIdentity& f) {
  double edge = 0, r = 0;
  Eigen::Vector3d pc;
  return mirror_patch(f.m, f.tree, f.n, f.img, &pc, &edge, &r);
}

}  // namespace

TEST(MapOrientation, TriangleOrientationAgainstAPlane) {
  Mesh plane;
  plane.V.resize(4, 3);
  plane.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  plane.F.resize(2, 3);
  plane.F << 0, 1, 2, 0, 2, 3;
  AabbTree tree(plane);
  Eigen::MatrixXd n = face_unit_normals(plane);
  EXPECT_NEAR(n(0, 2), 1.0, 1e-12) << "the plane's normal should be +z";
  const Eigen::Vector3d a(0.2, 0.2, 0), b(0.8, 0.2, 0), c(0.5, 0.7, 0);
  EXPECT_FALSE(image_triangle_flipped(tree, n, a, b, c, -1))
      << "a counter-clockwise triangle is not flipped";
  EXPECT_TRUE(image_triangle_flipped(tree, n, a, c, b, -1)) << "a clockwise triangle is flipped";
}

TEST(UntangleMap, IdentityHasNoFlipsAndIsLeftAlone) {
  CapsuleIdentity fixture;
  auto& [m, tree, n, img] = fixture;
  UntangleStats st = untangle_map(UntangleOptions(), m, m, tree, n, img);
  EXPECT_EQ(st.flipped_before, 0) << "the identity map has no flipped triangles";
  EXPECT_EQ(st.moved_vertices, 0) << "untangling must not touch a fold-free map";
}

TEST(UntangleMap, RemovesPlantedFolds) {
  CapsuleIdentity fixture;
  auto& [m, tree, n, img] = fixture;
  // Fold the map: send a handful of well-separated vertices to the image of a neighbour's
  // neighbour (past their ring), which flips their incident triangles.
  std::vector<int> planted;
  for (int f = 0; f < m.num_faces() && planted.size() < 6; f += m.num_faces() / 7) {
    const int v = m.F(f, 0), u = m.F(f, 1), w = m.F(f, 2);
    // Reflect v across the midpoint of its opposite edge (u, w): the face turns over.
    const Eigen::Vector3d q = img[static_cast<size_t>(u)].point +
                              img[static_cast<size_t>(w)].point - img[static_cast<size_t>(v)].point;
    img[static_cast<size_t>(v)] = tree.closest_point(q);
    planted.push_back(v);
  }
  const int before = count_flipped_images(m.F, img, tree, n);
  ASSERT_GT(before, 0) << "the planted folds should flip triangles";
  UntangleStats st = untangle_map(UntangleOptions(), m, m, tree, n, img);
  EXPECT_EQ(st.flipped_before, before) << "the stats should count the input's flips";
  EXPECT_EQ(st.flipped_after, 0) << "every planted fold should be removed";
  EXPECT_EQ(count_flipped_images(m.F, img, tree, n), 0)
      << "the returned map still has flipped triangles";
  // Far from the folds the map is still the identity, and near them it is close to it.
  double diag = (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm(), worst = 0;
  for (int v = 0; v < m.num_vertices(); ++v)
    worst = std::max(worst, (img[static_cast<size_t>(v)].point - m.V.row(v).transpose()).norm());
  EXPECT_LT(worst / diag, 0.05) << "untangling moved a vertex too far from its true image";
  EXPECT_LT(st.moved_vertices, m.num_vertices() / 4) << "untangling should stay local";
}

TEST(UntangleMap, RepeatedPassesNeverAddFlips) {
  // A mirrored patch, untangled by a single smoothing/relocation round so that the first pass
  // leaves flips: further passes (from its result) may only lower the count, and are skipped when
  // more than repeat_max_fraction of the triangles are left flipped.
  CapsuleIdentity fixture;
  ASSERT_GE(mirror_patch(fixture), 10) << "the patch should be mirrored";
  auto& [m, tree, n, img] = fixture;
  UntangleOptions one;
  one.chart.attempts = 0;
  one.max_rounds = 1;
  one.repeats = 1;
  std::vector<ClosestPoint> a = img;
  const UntangleStats sa = untangle_map(one, m, m, tree, n, a);
  ASSERT_GT(sa.flipped_after, 0) << "one round should leave flips for the test to mean anything";
  EXPECT_EQ(sa.passes, 1) << "repeats = 1 runs one pass";
  UntangleOptions three = one;
  three.repeats = 3;
  three.repeat_max_fraction = 1.0;
  std::vector<ClosestPoint> b = img;
  const UntangleStats sb = untangle_map(three, m, m, tree, n, b);
  EXPECT_GT(sb.passes, 1) << "flips were left, so a second pass should run";
  EXPECT_LE(sb.flipped_after, sa.flipped_after) << "a repeated pass must never add flips";
  EXPECT_EQ(sb.flipped_after, count_flipped_images(m.F, b, tree, n))
      << "the count must describe the map";
  UntangleOptions capped = three;
  capped.repeat_max_fraction = 0.0;
  std::vector<ClosestPoint> c = img;
  const UntangleStats sc = untangle_map(capped, m, m, tree, n, c);
  EXPECT_EQ(sc.passes, 1) << "with flips above repeat_max_fraction no pass is repeated";
}

TEST(UntangleMap, DisabledAndBadOptions) {
  CapsuleIdentity fixture;
  auto& [m, tree, n, img] = fixture;
  std::swap(img[0], img[1]);
  UntangleOptions off;
  off.max_rounds = 0;
  off.chart.attempts = 0;
  std::vector<ClosestPoint> copy = img;
  UntangleStats st = untangle_map(off, m, m, tree, n, copy);
  EXPECT_EQ(st.moved_vertices, 0)
      << "max_rounds = 0 and chart.attempts = 0 must leave the map as it is";
  UntangleOptions bad;
  bad.passes = 0;
  EXPECT_THROW(untangle_map(bad, m, m, tree, n, copy), UsageError) << "passes = 0 must be refused";
  UntangleOptions no_repeats;
  no_repeats.repeats = 0;
  EXPECT_THROW(untangle_map(no_repeats, m, m, tree, n, copy), UsageError)
      << "repeats = 0 must be refused";
  std::vector<ClosestPoint> short_images(3);
  EXPECT_THROW(untangle_map(UntangleOptions(), m, m, tree, n, short_images), AlgorithmError)
      << "an image count that does not match the source must be refused";
}

// A patch of the map mirrored within itself: its triangles are all inverted and its rim is torn.
// The chart step alone (no smoothing/relocation rounds) must untangle it, locally.
TEST(ChartUntangle, UnfoldsAMirroredPatchInAChart) {
  CapsuleIdentity fixture;
  auto& [m, tree, n, img] = fixture;
  double edge = 0, r = 0;
  Eigen::Vector3d pc;
  const int patch = mirror_patch(m, tree, n, img, &pc, &edge, &r);
  ASSERT_GE(patch, 10) << "the mirrored patch should hold a few rings of vertices";
  const int before = count_flipped_images(m.F, img, tree, n);
  ASSERT_GT(before, 10) << "mirroring a patch should flip its triangles";
  // A mirror moves images by up to 2 r = 6 edges: beyond the default max_move, which must then
  // refuse the repair and leave the map as it is.
  std::vector<ClosestPoint> guarded = img;
  ChartUntangleOptions strict;
  strict.max_move = 0.5;
  const ChartUntangleStats sg = untangle_in_charts(strict, m, m, tree, n, guarded);
  EXPECT_GE(sg.moved_too_far, 1) << "max_move = 0.5 edges should have refused a chart";
  EXPECT_EQ(sg.moved_vertices, 0) << "a refused chart must leave the map unchanged";
  ChartUntangleOptions opt;
  opt.max_move = 10.0;
  ChartUntangleStats st = untangle_in_charts(opt, m, m, tree, n, img);
  EXPECT_EQ(count_flipped_images(m.F, img, tree, n), 0) << "the chart step left flipped triangles";
  EXPECT_EQ(st.flipped_after, 0) << "the chart step's own count disagrees";
  EXPECT_GE(st.accepted, 1) << "at least one chart should have been kept";
  EXPECT_EQ(st.skipped_not_disk, 0) << "a patch on a capsule has a disk-shaped chart";
  // Only vertices near the patch moved, and none ended up far from its true image.
  for (int v = 0; v < m.num_vertices(); ++v) {
    const Eigen::Vector3d p = m.V.row(v).transpose();
    const double moved = (img[static_cast<size_t>(v)].point - p).norm();
    if ((p - pc).norm() > r + 8.0 * edge) {
      EXPECT_LT(moved, 1e-9) << "vertex " << v << " far from the patch moved";
    }
    EXPECT_LT(moved, 2.0 * r) << "vertex " << v << " was moved beyond the patch";
  }
}

TEST(ChartUntangle, BadOptionsAndCountsAreRefused) {
  CapsuleIdentity fixture;
  auto& [m, tree, n, img] = fixture;
  ChartUntangleOptions bad;
  bad.kernel_passes = 0;
  EXPECT_THROW(untangle_in_charts(bad, m, m, tree, n, img), UsageError)
      << "kernel_passes = 0 must be refused";
  bad = ChartUntangleOptions();
  bad.margin = 0.7;
  EXPECT_THROW(untangle_in_charts(bad, m, m, tree, n, img), UsageError)
      << "a margin >= 0.5 (an empty kernel) must be refused";
  std::vector<ClosestPoint> short_images(3);
  EXPECT_THROW(untangle_in_charts(ChartUntangleOptions(), m, m, tree, n, short_images),
               AlgorithmError)
      << "an image count that does not match the source must be refused";
  const ChartUntangleStats st = untangle_in_charts(ChartUntangleOptions(), m, m, tree, n, img);
  EXPECT_EQ(st.moved_vertices, 0) << "a fold-free map must be left alone";
}

TEST(JointRelocation, SwappedCornersAreSwappedBack) {
  CapsuleIdentity fixture;
  auto& [m, tree, n, img] = fixture;
  // Swap the images of two corners of a face: the faces around them turn over, and moving
  // either corner alone cannot undo it (its true image is taken by the other).
  const int f = m.num_faces() / 2, u = m.F(f, 0), v = m.F(f, 1);
  std::swap(img[static_cast<size_t>(u)], img[static_cast<size_t>(v)]);
  const int before = count_flipped_images(m.F, img, tree, n);
  ASSERT_GT(before, 0) << "the swap should flip triangles";
  UntangleOptions o;
  const JointRelocationStats st = relocate_corners_jointly(o, m, m, tree, n, img);
  EXPECT_EQ(st.flipped_before, before) << "the stats should count the input's flips";
  EXPECT_EQ(st.flipped_after, 0) << "moving the two corners together should unfold the swap";
  EXPECT_EQ(count_flipped_images(m.F, img, tree, n), 0) << "the returned map is still flipped";
  EXPECT_GE(st.moves, 2) << "both swapped corners have to move";
  double diag = (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm(), worst = 0;
  for (int w = 0; w < m.num_vertices(); ++w)
    worst = std::max(worst, (img[static_cast<size_t>(w)].point - m.V.row(w).transpose()).norm());
  EXPECT_LT(worst / diag, 0.05) << "a repaired corner ended up far from its true image";
}

TEST(JointRelocation, NeverAddsFlipsAndLeavesFoldFreeMapsAlone) {
  CapsuleIdentity fixture;
  auto& [m, tree, n, img] = fixture;
  const std::vector<ClosestPoint> identity = img;
  JointRelocationStats st = relocate_corners_jointly(UntangleOptions(), m, m, tree, n, img);
  EXPECT_EQ(st.flipped_before, 0) << "the identity map has no flipped triangles";
  EXPECT_EQ(st.moves, 0) << "a fold-free map must not be touched";
  for (int v = 0; v < m.num_vertices(); ++v)
    EXPECT_EQ(img[static_cast<size_t>(v)].point, identity[static_cast<size_t>(v)].point)
        << "vertex " << v << " moved on a fold-free map";
  // A badly tangled patch: whatever it manages, the count never goes up.
  Eigen::Vector3d pc;
  double edge = 0, r = 0;
  mirror_patch(m, tree, n, img, &pc, &edge, &r);
  const int before = count_flipped_images(m.F, img, tree, n);
  ASSERT_GT(before, 0) << "the mirrored patch should flip triangles";
  st = relocate_corners_jointly(UntangleOptions(), m, m, tree, n, img);
  EXPECT_LE(st.flipped_after, before) << "joint relocation added flipped triangles";
  EXPECT_EQ(count_flipped_images(m.F, img, tree, n), st.flipped_after)
      << "the reported count disagrees with the map";
  UntangleOptions bad;
  bad.joint_candidates = 0;
  EXPECT_THROW(relocate_corners_jointly(bad, m, m, tree, n, img), UsageError)
      << "joint_candidates = 0 must be refused";
}

TEST(UntangleMap, KnownFlagsGiveTheSameResultAndComeBackUpToDate) {
  // Passing the input's flags (as run_reproject does) must not change anything, and the flags
  // returned must be flipped_image_faces of the result, for the mirrored patch with one
  // round (flips left, so a second pass and its flags are exercised) and with the defaults.
  for (const int rounds : {1, UntangleOptions().max_rounds}) {
    CapsuleIdentity fixture;
    ASSERT_GE(mirror_patch(fixture), 10) << "the patch should be mirrored";
    auto& [m, tree, n, img] = fixture;
    UntangleOptions o;
    o.max_rounds = rounds;
    o.repeat_max_fraction = 1.0;
    std::vector<ClosestPoint> a = img, b = img;
    const UntangleStats sa = untangle_map(o, m, m, tree, n, a);
    std::vector<char> flags;
    count_flipped_images(m.F, b, tree, n, &flags);
    const UntangleStats sb = untangle_map(o, m, m, tree, n, b, &flags);
    EXPECT_EQ(sa.flipped_before, sb.flipped_before) << "rounds " << rounds;
    EXPECT_EQ(sa.flipped_after, sb.flipped_after) << "rounds " << rounds;
    EXPECT_EQ(sa.passes, sb.passes) << "rounds " << rounds;
    for (size_t v = 0; v < a.size(); ++v)
      ASSERT_TRUE(a[v].face == b[v].face && a[v].point == b[v].point)
          << "rounds " << rounds << ": vertex " << v << " differs when the flags are given";
    std::vector<char> fresh;
    count_flipped_images(m.F, b, tree, n, &fresh);
    EXPECT_EQ(flags, fresh) << "rounds " << rounds << ": the returned flags are stale";
    std::vector<char> none;
    std::vector<ClosestPoint> c = img;
    untangle_map(o, m, m, tree, n, c, &none);
    EXPECT_EQ(none, fresh) << "rounds " << rounds << ": flags computed inside differ";
  }
}

TEST(UntangleMap, SharedGeometryGivesTheSameResultAndMustFit) {
  CapsuleIdentity fixture;
  ASSERT_GE(mirror_patch(fixture), 10) << "the patch should be mirrored";
  auto& [m, tree, n, img] = fixture;
  std::vector<ClosestPoint> a = img, b = img;
  const UntangleStats sa = untangle_map(UntangleOptions(), m, m, tree, n, a);
  const UntangleGeometry geometry(m, m);
  const UntangleStats sb = untangle_map(UntangleOptions(), m, m, tree, n, b, nullptr, &geometry);
  EXPECT_EQ(sa.flipped_after, sb.flipped_after) << "the shared geometry changed the result";
  EXPECT_EQ(sa.moved_vertices, sb.moved_vertices) << "the shared geometry changed the result";
  for (size_t v = 0; v < a.size(); ++v)
    ASSERT_TRUE(a[v].face == b[v].face && a[v].point == b[v].point)
        << "vertex " << v << " differs with the shared geometry";
  CapsuleOptions shorter;
  shorter.length = 1.0;
  const Mesh other = make_capsule(shorter).mesh;
  ASSERT_NE(other.num_vertices(), m.num_vertices()) << "the other capsule should differ in size";
  const UntangleGeometry wrong(other, other);
  std::vector<ClosestPoint> c = img;
  EXPECT_THROW(untangle_map(UntangleOptions(), m, m, tree, n, c, nullptr, &wrong), AlgorithmError)
      << "a geometry built for other meshes must be refused";
}
