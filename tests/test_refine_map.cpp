// refine_map: the ARAP relaxation on the target leaves exact maps alone (identity, a scaled
// copy), relaxes a planted local slide (and with the isotropic pull too), never adds a flipped
// triangle, and does not depend on the thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>

#include "common/aabb_tree.h"
#include "common/errors.h"
#include "common/map_orientation.h"
#include "common/synthetic_shapes.h"
#include "stages/reproject/refine_map.h"

using namespace xparam;

namespace {

std::vector<ClosestPoint> images_of(const Eigen::MatrixXd& P, const AabbTree& tree) {
  std::vector<ClosestPoint> img(static_cast<size_t>(P.rows()));
  for (Eigen::Index v = 0; v < P.rows(); ++v)
    img[static_cast<size_t>(v)] = tree.closest_point(P.row(v).transpose());
  return img;
}

double mean_error(const Eigen::MatrixXd& truth, const std::vector<ClosestPoint>& img) {
  double s = 0;
  for (Eigen::Index v = 0; v < truth.rows(); ++v)
    s += (img[static_cast<size_t>(v)].point - truth.row(v).transpose()).norm();
  return s / static_cast<double>(truth.rows());
}

double max_error(const Eigen::MatrixXd& truth, const std::vector<ClosestPoint>& img) {
  double s = 0;
  for (Eigen::Index v = 0; v < truth.rows(); ++v)
    s = std::max(s, (img[static_cast<size_t>(v)].point - truth.row(v).transpose()).norm());
  return s;
}

// The capsule lies along x (cap centres at x = -1 and 1). The vertices of the cylinder's middle
// slide along the axis by a smooth bump of half-width `width`: up to `amount` at x = 0, so one
// side of the bump is stretched and the other compressed, as a part map that slides a feature
// along a limb does.
Eigen::MatrixXd slid(const Mesh& m, double amount, double width = 0.3) {
  Eigen::MatrixXd P = m.V;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double x = m.V(v, 0) / width;
    if (std::abs(x) < 1.0) P(v, 0) += amount * std::cos(0.5 * M_PI * x) * std::cos(0.5 * M_PI * x);
  }
  return P;
}

RefineOptions on() { return RefineOptions(); }

// The map of a small slide with one planted fold: a corner of face 100 reflected across the
// midpoint of its opposite edge (75 of the capsule's 3810 triangles flip).
std::vector<ClosestPoint> slid_with_a_fold(const Mesh& m, const AabbTree& tree) {
  std::vector<ClosestPoint> img = images_of(slid(m, 0.2), tree);
  const int v = m.F(100, 0), u = m.F(100, 1), w = m.F(100, 2);
  img[static_cast<size_t>(v)] =
      tree.closest_point(img[static_cast<size_t>(u)].point + img[static_cast<size_t>(w)].point -
                         img[static_cast<size_t>(v)].point);
  return img;
}

// The capsule, its tree, face normals and mean edge, and the map of a slide of 2 mean edges
// over a bump 10 edges wide (the kind of error the stitched maps have at part boundaries); bind
// with a structured binding.
struct SlidCapsule {
  Mesh m = make_capsule().mesh;
  AabbTree tree{m};
  Eigen::MatrixXd n = face_unit_normals(m);
  double edge = mean_edge_length(m);
  std::vector<ClosestPoint> img = images_of(slid(m, 2.0 * edge, 5.0 * edge), tree);
};

}  // namespace

TEST(RefineMap, CapsuleRunsAlongX) {
  const Mesh m = make_capsule().mesh;
  const Eigen::Vector3d lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
  EXPECT_NEAR(hi.x() - lo.x(), 2.6, 0.02) << "the tests assume the capsule's axis is x";
  EXPECT_NEAR(hi.y() - lo.y(), 0.6, 0.02) << "the tests assume the capsule's axis is x";
}

TEST(RefineMap, IdentityIsLeftAlone) {
  const Mesh m = make_capsule().mesh;
  const AabbTree tree(m);
  const Eigen::MatrixXd n = face_unit_normals(m);
  std::vector<ClosestPoint> img = images_of(m.V, tree);
  const RefineStats st = refine_map(on(), m, m, tree, n, img);
  EXPECT_EQ(st.iterations, RefineOptions().iterations)
      << "the refinement should run its iterations";
  EXPECT_LT(st.energy_before, 1e-12) << "the identity is rigid: its ARAP energy is zero";
  EXPECT_LT(max_error(m.V, img), 1e-9) << "the refinement moved the images of an exact map";
}

TEST(RefineMap, ScaledCopyIsLeftAlone) {
  // The target is the source scaled by 2.5 and moved: the global scale is part of the model.
  const Mesh m = make_capsule().mesh;
  Mesh t = m;
  t.V = (m.V * 2.5).rowwise() + Eigen::RowVector3d(3, -1, 2);
  const AabbTree tree(t);
  const Eigen::MatrixXd n = face_unit_normals(t);
  std::vector<ClosestPoint> img = images_of(t.V, tree);
  refine_map(on(), m, t, tree, n, img);
  EXPECT_LT(max_error(t.V, img), 1e-8) << "a similarity is rigid up to the global scale";
}

TEST(RefineMap, SpreadsAPlantedSlideWithoutFlips) {
  SlidCapsule fixture;
  auto& [m, tree, n, edge, img] = fixture;
  ASSERT_EQ(count_flipped_images(m.F, img, tree, n), 0) << "the slid map should still be fold-free";
  const double mean_before = mean_error(m.V, img), max_before = max_error(m.V, img);
  ASSERT_GT(max_before, 1.9 * edge) << "the planted slide should be a real error";
  const RefineStats st = refine_map(RefineOptions(), m, m, tree, n, img);
  // The local strain relaxes and the images slide back: measured peak 2.0 -> 0.17 edges, mean
  // 0.220 -> 0.127 edges (what is left is the slide spread along the cylinder, which costs
  // little rigidity and relaxes slowly), energy / 700.
  EXPECT_LT(st.energy_after, 0.01 * st.energy_before) << "the ARAP energy should drop 100-fold";
  EXPECT_LT(max_error(m.V, img), 0.15 * max_before)
      << "the refinement should relax the bump's peak (" << max_before / edge << " -> "
      << max_error(m.V, img) / edge << " edges)";
  EXPECT_LT(mean_error(m.V, img), 0.75 * mean_before)
      << "the refinement should undo part of the slide (" << mean_before / edge << " -> "
      << mean_error(m.V, img) / edge << " edges)";
  EXPECT_EQ(count_flipped_images(m.F, img, tree, n), 0) << "the refinement flipped triangles";
  EXPECT_LE(st.bad_after, st.bad_before) << "the refinement may never add flipped triangles";
}

TEST(RefineMap, IsotropicPullRelaxesThePeak) {
  // normal_weight 0: one pre-factored direct solve per iteration, the pull holding the images
  // in every direction, so the spread slide stays (measured peak 2.0 -> 0.54 edges at weight
  // 0.3, mean 0.220 -> 0.219).
  SlidCapsule fixture;
  auto& [m, tree, n, edge, img] = fixture;
  const double mean_before = mean_error(m.V, img), max_before = max_error(m.V, img);
  RefineOptions iso;
  iso.iterations = 10;
  iso.surface_weight = 0.3;
  iso.normal_weight = 0;
  const RefineStats st = refine_map(iso, m, m, tree, n, img);
  EXPECT_LT(st.energy_after, 0.1 * st.energy_before) << "the ARAP energy should drop tenfold";
  EXPECT_LT(max_error(m.V, img), 0.35 * max_before) << "the bump's peak should relax";
  EXPECT_LT(mean_error(m.V, img), 1.1 * mean_before) << "the refinement moved images away";
  EXPECT_EQ(count_flipped_images(m.F, img, tree, n), 0) << "the refinement flipped triangles";
}

TEST(RefineMap, SkipsMapsWithManyFlips) {
  const Mesh m = make_capsule().mesh;
  const AabbTree tree(m);
  const Eigen::MatrixXd n = face_unit_normals(m);
  std::vector<ClosestPoint> img = slid_with_a_fold(m, tree);
  ASSERT_GT(count_flipped_images(m.F, img, tree, n), 0) << "the planted fold should flip triangles";
  const std::vector<ClosestPoint> copy = img;
  RefineOptions strict;
  strict.max_bad_fraction = 0;
  const RefineStats st = refine_map(strict, m, m, tree, n, img);
  EXPECT_TRUE(st.skipped) << "a map with more bad triangles than max_bad_fraction is refined";
  EXPECT_GT(st.bad_before, 0) << "the skip should report the bad triangles";
  for (size_t i = 0; i < img.size(); ++i)
    ASSERT_EQ(img[i].point, copy[i].point) << "a skipped refinement changed vertex " << i;
  // The fold flips 75 of the capsule's 3810 triangles (2 %).
  std::vector<ClosestPoint> again = copy;
  RefineOptions lenient;
  lenient.max_bad_fraction = 0.05;
  EXPECT_FALSE(refine_map(lenient, m, m, tree, n, again).skipped)
      << "a map with fewer bad triangles than max_bad_fraction should be refined";
}

TEST(RefineMap, SameResultOnAnyThreadCount) {
  const Mesh m = make_capsule().mesh;
  const AabbTree tree(m);
  const Eigen::MatrixXd n = face_unit_normals(m);
  std::vector<ClosestPoint> a = images_of(slid(m, 0.2), tree), b = a;
  RefineOptions o = on();
  o.threads = 1;
  refine_map(o, m, m, tree, n, a);
  o.threads = 2;
  refine_map(o, m, m, tree, n, b);
  for (size_t v = 0; v < a.size(); ++v) {
    ASSERT_EQ(a[v].face, b[v].face) << "vertex " << v << ": the thread count changed the map";
    ASSERT_EQ(a[v].point, b[v].point) << "vertex " << v << ": the thread count changed the map";
  }
}

TEST(RefineMap, DisabledAndBadOptions) {
  const Mesh m = make_capsule().mesh;
  const AabbTree tree(m);
  const Eigen::MatrixXd n = face_unit_normals(m);
  std::vector<ClosestPoint> img = images_of(slid(m, 0.2), tree);
  const std::vector<ClosestPoint> copy = img;
  RefineOptions off;
  off.iterations = 0;
  const RefineStats st = refine_map(off, m, m, tree, n, img);
  EXPECT_EQ(st.iterations, 0) << "iterations = 0 must disable the refinement";
  EXPECT_EQ(img[7].point, copy[7].point) << "a disabled refinement changed the map";
  // Each out-of-range option, with what the refusal is about.
  const std::vector<std::pair<std::function<void(RefineOptions&)>, const char*>> bad_options = {
      {[](RefineOptions& o) { o.surface_weight = 0; }, "surface_weight 0"},
      {[](RefineOptions& o) { o.max_step = -1; }, "max_step < 0"},
      {[](RefineOptions& o) { o.normal_weight = -1; }, "normal_weight < 0"},
      {[](RefineOptions& o) { o.cg_iterations = 0; }, "cg_iterations 0"},
      {[](RefineOptions& o) { o.max_bad_fraction = -0.5; }, "max_bad_fraction < 0"},
      {[](RefineOptions& o) { o.iterations = -2; }, "iterations < 0"}};
  for (const auto& [set, what] : bad_options) {
    RefineOptions bad = on();
    set(bad);
    EXPECT_THROW(refine_map(bad, m, m, tree, n, img), UsageError) << what << " accepted";
  }
  std::vector<ClosestPoint> short_images(3);
  EXPECT_THROW(refine_map(on(), m, m, tree, n, short_images), AlgorithmError)
      << "an image count that does not match the source must be refused";
}

TEST(RefineMap, AndersonMixingLowersTheEnergySooner) {
  // With few iterations the slide is still relaxing; mixing the last iterations must end lower
  // than the plain iterations (a wrong mixing would be rejected by the energy check and end
  // where the plain ones do), and keep every guarantee of the plain step.
  SlidCapsule plain_fixture, mixed_fixture;
  RefineOptions plain;
  plain.iterations = 6;
  RefineOptions mixed = plain;
  mixed.anderson = 5;
  const RefineStats a = refine_map(plain, plain_fixture.m, plain_fixture.m, plain_fixture.tree,
                                   plain_fixture.n, plain_fixture.img);
  auto& [m, tree, n, edge, img] = mixed_fixture;
  const RefineStats b = refine_map(mixed, m, m, tree, n, img);
  EXPECT_LT(b.energy_after, 0.9 * a.energy_after)
      << "Anderson mixing should relax faster (" << a.energy_after << " plain, " << b.energy_after
      << " mixed, after 6 iterations)";
  EXPECT_LT(b.anderson_rejected, b.iterations) << "every mixed step was rejected";
  EXPECT_EQ(count_flipped_images(m.F, img, tree, n), 0) << "the mixed steps flipped triangles";
  RefineOptions bad;
  bad.anderson = -1;
  EXPECT_THROW(refine_map(bad, m, m, tree, n, img), UsageError) << "anderson < 0 must be refused";
}

TEST(RefineMap, HalfStepsNeverAddBadTrianglesAndLetMoreThrough) {
  // A slide of 6 mean edges over a bump 3 edges wide folds the map (measured 202 flipped
  // triangles); many of the solve's moves would turn further triangles bad. Undoing them whole
  // stalls the relaxation (measured energy 0.33 -> 0.38, 1057 moves undone); halving them first
  // lets it through (0.33 -> 0.031, 202 -> 187 flips).
  const Mesh m = make_capsule().mesh;
  const AabbTree tree(m);
  const Eigen::MatrixXd n = face_unit_normals(m);
  const double edge = mean_edge_length(m);
  double energy[2] = {0, 0};
  for (bool half : {false, true}) {
    std::vector<ClosestPoint> img = images_of(slid(m, 6.0 * edge, 3.0 * edge), tree);
    const int before = count_flipped_images(m.F, img, tree, n);
    ASSERT_GT(before, 0) << "the planted slide should fold the map";
    RefineOptions o;
    o.max_bad_fraction = 1;
    o.half_steps = half;
    const RefineStats st = refine_map(o, m, m, tree, n, img);
    ASSERT_FALSE(st.skipped) << "the folded map should be refined";
    EXPECT_GT(st.reverted, 0) << "the fold should make the guard halve or undo moves";
    EXPECT_LE(st.bad_after, st.bad_before) << "half steps " << half << " added bad triangles";
    EXPECT_LE(count_flipped_images(m.F, img, tree, n), before)
        << "half steps " << half << " added flipped triangles";
    energy[half ? 1 : 0] = st.energy_after;
  }
  EXPECT_LT(energy[1], 0.5 * energy[0])
      << "halving the guarded moves should relax further than undoing them (" << energy[0]
      << " undone, " << energy[1] << " halved)";
}

TEST(RefineMap, KnownFlagsGiveTheSameResultAndComeBackUpToDate) {
  // One planted fold, so that some faces are bad throughout: the flags given in must not change
  // the result, and those returned must be flipped_image_faces of the output.
  const Mesh m = make_capsule().mesh;
  const AabbTree tree(m);
  const Eigen::MatrixXd n = face_unit_normals(m);
  std::vector<ClosestPoint> img = slid_with_a_fold(m, tree);
  RefineOptions o;
  o.max_bad_fraction = 0.05;
  std::vector<ClosestPoint> a = img, b = img;
  const RefineStats sa = refine_map(o, m, m, tree, n, a);
  std::vector<char> flags;
  ASSERT_GT(count_flipped_images(m.F, b, tree, n, &flags), 0) << "the fold should flip triangles";
  const RefineStats sb = refine_map(o, m, m, tree, n, b, &flags);
  EXPECT_EQ(sa.bad_before, sb.bad_before) << "bad triangles of the input differ";
  EXPECT_EQ(sa.bad_after, sb.bad_after) << "bad triangles of the output differ";
  for (size_t i = 0; i < a.size(); ++i)
    ASSERT_TRUE(a[i].face == b[i].face && a[i].point == b[i].point)
        << "vertex " << i << " differs when the flags are given";
  std::vector<char> fresh;
  count_flipped_images(m.F, b, tree, n, &fresh);
  EXPECT_EQ(flags, fresh) << "the returned flags are stale";
  std::vector<char> none;
  std::vector<ClosestPoint> c = img;
  refine_map(o, m, m, tree, n, c, &none);
  EXPECT_EQ(none, fresh) << "flags computed inside differ";
}
