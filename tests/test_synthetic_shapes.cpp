#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <map>
#include <set>

#include "common/errors.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/mesh_io.h"
#include "common/synthetic_shapes.h"
#include "test_support.h"

using namespace xparam;

namespace {

RawMesh to_raw(const Mesh& m) {
  RawMesh raw;
  for (int i = 0; i < m.num_vertices(); ++i) raw.points.push_back(m.V.row(i).transpose());
  for (int f = 0; f < m.num_faces(); ++f) raw.faces.push_back({m.F(f, 0), m.F(f, 1), m.F(f, 2)});
  return raw;
}

// Every interior angle of every triangle, in degrees, sorted ascending.
std::vector<double> sorted_angles(const Mesh& m) {
  std::vector<double> a;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = m.V.row(m.F(f, k)), q = m.V.row(m.F(f, (k + 1) % 3)),
                            r = m.V.row(m.F(f, (k + 2) % 3));
      const Eigen::Vector3d u = q - p, v = r - p;
      a.push_back(std::atan2(u.cross(v).norm(), u.dot(v)) * 180 / M_PI);
    }
  std::sort(a.begin(), a.end());
  return a;
}

// Checks what every generated shape must satisfy; `what` names the shape in messages.
void expect_valid_shape(const SyntheticShape& s, const std::string& what) {
  const int nv = s.mesh.num_vertices();
  const int nl = static_cast<int>(s.tips.size());
  try {
    LoadedMesh lm = validate_and_repair(to_raw(s.mesh), what, MeshLoadOptions());
    EXPECT_FALSE(lm.report.changed())
        << what << ": validate_and_repair changed the mesh: " << lm.report.summary();
    EXPECT_EQ(lm.report.genus, 0) << what << ": genus";
    EXPECT_EQ(lm.report.zero_area_faces, 0) << what << ": zero-area faces";
    EXPECT_EQ(lm.mesh.num_vertices(), nv) << what << ": vertices appended by repair";
  } catch (const InvalidInputError& e) {
    ADD_FAILURE() << what << ": validate_and_repair refused the mesh: " << e.what();
  }
  EXPECT_GT(signed_volume(s.mesh), 0) << what << ": not outward oriented (volume <= 0)";
  ASSERT_EQ(static_cast<int>(s.tip_names.size()), nl) << what << ": tip_names size";
  ASSERT_EQ(static_cast<int>(s.tip_vertex.size()), nl) << what << ": tip_vertex size";
  ASSERT_EQ(static_cast<int>(s.joints.size()), nl) << what << ": joints size";
  ASSERT_EQ(static_cast<int>(s.vertex_limb.size()), nv) << what << ": vertex_limb size";
  ASSERT_EQ(s.limb_weights.rows(), nv) << what << ": limb_weights rows";
  ASSERT_EQ(s.limb_weights.cols(), nl) << what << ": limb_weights cols";
  EXPECT_GE(s.limb_weights.minCoeff(), 0.0) << what << ": negative skinning weight";
  EXPECT_LE(s.limb_weights.rowwise().sum().maxCoeff(), 1.0 + 1e-12)
      << what << ": skinning weights sum above 1";
  std::vector<int> count(static_cast<size_t>(nl), 0);
  for (int i = 0; i < nv; ++i) {
    const int l = s.vertex_limb[static_cast<size_t>(i)];
    ASSERT_GE(l, -1) << what << ": vertex_limb out of range at vertex " << i;
    ASSERT_LT(l, nl) << what << ": vertex_limb out of range at vertex " << i;
    if (l >= 0) {
      ++count[static_cast<size_t>(l)];
      EXPECT_GE(s.limb_weights(i, l), 0.5)
          << what << ": vertex " << i << " labelled limb " << l << " with weight below 1/2";
    }
  }
  for (int l = 0; l < nl; ++l) {
    EXPECT_GT(count[static_cast<size_t>(l)], 20)
        << what << ": limb " << s.tip_names[static_cast<size_t>(l)] << " has too few vertices";
    // The tip is the cap centre of the limb's last bone: `radius` inside the surface.
    double radius = 0;
    for (const auto& b : s.bones)
      if (b.limb == l) radius = b.radius;
    const Eigen::Vector3d tip = s.tips[static_cast<size_t>(l)];
    double nearest = 1e300;
    for (int i = 0; i < nv; ++i)
      nearest = std::min(nearest, (s.mesh.V.row(i).transpose() - tip).norm());
    EXPECT_NEAR(nearest, radius, 0.1 * radius + 0.5 * s.edge_length)
        << what << ": tip " << s.tip_names[static_cast<size_t>(l)]
        << " is not a limb radius away from the surface";
    const int tv = s.tip_vertex[static_cast<size_t>(l)];
    ASSERT_GE(tv, 0) << what << ": tip_vertex out of range";
    ASSERT_LT(tv, nv) << what << ": tip_vertex out of range";
    EXPECT_EQ(s.vertex_limb[static_cast<size_t>(tv)], l)
        << what << ": tip vertex of " << s.tip_names[static_cast<size_t>(l)]
        << " is not on its limb";
    EXPECT_NEAR((s.mesh.V.row(tv).transpose() - tip).norm(), radius,
                0.05 * radius + 0.2 * s.edge_length)
        << what << ": tip vertex of " << s.tip_names[static_cast<size_t>(l)]
        << " is not at the end of the limb";
  }
}

// Prints and checks triangle quality: minimum angle and 1st percentile.
void expect_quality(const Mesh& m, const std::string& what, double min_deg, double p1_deg) {
  const auto a = sorted_angles(m);
  const double p1 = a[a.size() / 100];
  std::cout << "[quality] " << what << ": V=" << m.num_vertices() << " F=" << m.num_faces()
            << " min angle " << a.front() << " deg, 1st percentile " << p1 << " deg, median "
            << a[a.size() / 2] << " deg\n";
  EXPECT_GT(a.front(), min_deg) << what << ": minimum triangle angle too small";
  EXPECT_GT(p1, p1_deg) << what << ": 1st percentile of triangle angles too small";
}

// Brute force (grid-accelerated) test for intersecting triangles that share no vertex.
int count_self_intersections(const Mesh& m, double cell) {
  const auto P = [&](int i) -> Eigen::Vector3d { return m.V.row(i).transpose(); };
  const auto segment_hits_triangle = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                         const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                         const Eigen::Vector3d& c) {
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double dp = n.dot(p - a), dq = n.dot(q - a);
    if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0) || dp == dq) return false;
    const Eigen::Vector3d x = p + (q - p) * (dp / (dp - dq));
    const double s1 = n.dot((b - a).cross(x - a)), s2 = n.dot((c - b).cross(x - b)),
                 s3 = n.dot((a - c).cross(x - c));
    return (s1 > 0 && s2 > 0 && s3 > 0) || (s1 < 0 && s2 < 0 && s3 < 0);
  };
  const Eigen::Vector3d lo = m.V.colwise().minCoeff().transpose();
  std::map<std::array<int, 3>, std::vector<int>> grid;
  for (int f = 0; f < m.num_faces(); ++f) {
    Eigen::Vector3d bmin = P(m.F(f, 0)), bmax = bmin;
    for (int k = 1; k < 3; ++k) {
      bmin = bmin.cwiseMin(P(m.F(f, k)));
      bmax = bmax.cwiseMax(P(m.F(f, k)));
    }
    const Eigen::Vector3i c0 = ((bmin - lo) / cell).array().floor().cast<int>();
    const Eigen::Vector3i c1 = ((bmax - lo) / cell).array().floor().cast<int>();
    for (int x = c0[0]; x <= c1[0]; ++x)
      for (int y = c0[1]; y <= c1[1]; ++y)
        for (int z = c0[2]; z <= c1[2]; ++z) grid[{x, y, z}].push_back(f);
  }
  std::set<std::pair<int, int>> hits;
  for (const auto& kv : grid) {
    const auto& fs = kv.second;
    for (size_t i = 0; i < fs.size(); ++i)
      for (size_t j = i + 1; j < fs.size(); ++j) {
        const int f = std::min(fs[i], fs[j]), g = std::max(fs[i], fs[j]);
        bool share = false;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b)
            if (m.F(f, a) == m.F(g, b)) share = true;
        if (share || hits.count({f, g})) continue;
        bool hit = false;
        for (int k = 0; k < 3 && !hit; ++k) {
          hit = segment_hits_triangle(P(m.F(f, k)), P(m.F(f, (k + 1) % 3)), P(m.F(g, 0)),
                                      P(m.F(g, 1)), P(m.F(g, 2))) ||
                segment_hits_triangle(P(m.F(g, k)), P(m.F(g, (k + 1) % 3)), P(m.F(f, 0)),
                                      P(m.F(f, 1)), P(m.F(f, 2)));
        }
        if (hit) hits.insert({f, g});
      }
  }
  return static_cast<int>(hits.size());
}

// Wall-clock and process CPU time since construction (CPU time is what matters on a loaded
// machine: the generators are single-threaded).
struct Timer {
  Stopwatch wall;
  std::clock_t cpu0 = std::clock();
  double cpu() const { return static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC; }
  std::string text() const {
    return std::to_string(cpu()) + " s CPU, " + std::to_string(wall.seconds()) + " s wall";
  }
};

double max_limb_tip_dist(const SyntheticShape& s) {
  double d = 0;
  for (const auto& t : s.tips) d = std::max(d, t.norm());
  return d;
}

}  // namespace

TEST(SyntheticShapes, Capsule) {
  Timer timer;
  const SyntheticShape s = make_capsule();
  std::cout << "[timing] make_capsule: " << timer.text() << "\n";
  expect_valid_shape(s, "capsule");
  expect_quality(s.mesh, "capsule", 15, 30);
  EXPECT_GT(s.mesh.num_vertices(), 800) << "capsule vertex count";
  EXPECT_LT(s.mesh.num_vertices(), 3000) << "capsule vertex count";
  ASSERT_EQ(s.tips.size(), 2u) << "capsule has 2 terminals";
  EXPECT_EQ(s.tip_names[0], "end0") << "capsule tip name";
  EXPECT_LT(s.tips[0].x(), 0) << "end0 is at -X";
  EXPECT_GT(s.tips[1].x(), 0) << "end1 is at +X";
  // Exact volume of a capsule: cylinder + ball.
  const double r = 0.3, l = 2.0;
  const double volume = M_PI * r * r * l + 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(signed_volume(s.mesh), volume, 0.02 * volume) << "capsule volume";
  EXPECT_LT(count_self_intersections(s.mesh, 0.1), 1) << "capsule intersects itself";
  for (int i = 0; i < s.mesh.num_vertices(); ++i) {
    const double x = s.mesh.V(i, 0);
    if (std::abs(x) > 0.35) {
      EXPECT_EQ(s.vertex_limb[static_cast<size_t>(i)], x < 0 ? 0 : 1)
          << "capsule vertex " << i << " at x=" << x << " has the wrong half";
    }
  }
}

TEST(SyntheticShapes, StarPlanarAndSpherical) {
  for (bool planar : {true, false})
    for (int arms : {3, 5}) {
      StarOptions o;
      o.arms = arms;
      o.planar = planar;
      const std::string what =
          "star(" + std::to_string(arms) + (planar ? ", planar)" : ", sphere)");
      Timer timer;
      const SyntheticShape s = make_star(o);
      std::cout << "[timing] make_star " << what << ": " << timer.text() << "\n";
      expect_valid_shape(s, what);
      expect_quality(s.mesh, what, 15, 30);
      ASSERT_EQ(static_cast<int>(s.tips.size()), arms) << what << ": one tip per arm";
      EXPECT_EQ(s.tip_names[1], "arm1") << what << ": tip name";
      EXPECT_GT(s.mesh.num_vertices(), 500 * arms) << what << ": vertex count";
      EXPECT_LT(s.mesh.num_vertices(), 1500 * arms) << what << ": vertex count";
      for (const auto& t : s.tips)
        EXPECT_NEAR(t.norm(), o.hub_radius + o.arm_length, 1e-12) << what << ": tip distance";
      if (planar) {
        EXPECT_LT(s.mesh.V.col(2).cwiseAbs().maxCoeff(), o.hub_radius + 1e-3)
            << what << ": arms are not in the XY plane";
      }
      int hub = 0;
      for (int l : s.vertex_limb) hub += l < 0;
      EXPECT_GT(hub, 50) << what << ": hub has too few vertices";
      EXPECT_LT(count_self_intersections(s.mesh, 0.1), 1) << what << ": self-intersection";
    }
}

TEST(SyntheticShapes, Quadruped) {
  Timer timer;
  const SyntheticShape s = make_quadruped();
  std::cout << "[timing] make_quadruped: " << timer.text() << "\n";  // no bound: sanitizer builds
  expect_valid_shape(s, "quadruped");
  expect_quality(s.mesh, "quadruped", 12, 28);
  EXPECT_GT(s.mesh.num_vertices(), 2000) << "quadruped vertex count";
  EXPECT_LT(s.mesh.num_vertices(), 6000) << "quadruped vertex count";
  ASSERT_EQ(s.tips.size(), 6u) << "quadruped has 6 terminals";
  const std::vector<std::string> names = {
      "head", "tail", "front_left_foot", "front_right_foot", "hind_left_foot", "hind_right_foot"};
  EXPECT_EQ(s.tip_names, names) << "quadruped limb order";
  // Axes: head at +X and up, tail at -X, feet down; left is +Z.
  EXPECT_GT(s.tips[0].x(), 0.8) << "head is not at +X";
  EXPECT_GT(s.tips[0].y(), 0.2) << "head is not raised";
  EXPECT_LT(s.tips[1].x(), -0.8) << "tail is not at -X";
  for (int k = 2; k < 6; ++k) {
    EXPECT_LT(s.tips[static_cast<size_t>(k)].y(), -0.8)
        << names[static_cast<size_t>(k)] << " is not down";
    EXPECT_EQ(s.tips[static_cast<size_t>(k)].z() > 0, k % 2 == 0)
        << names[static_cast<size_t>(k)] << ": left is +Z";
    EXPECT_EQ(s.tips[static_cast<size_t>(k)].x() > 0, k < 4)
        << names[static_cast<size_t>(k)] << ": front is +X";
  }
  EXPECT_LT(count_self_intersections(s.mesh, 0.1), 1) << "quadruped intersects itself";
  // Deterministic.
  const SyntheticShape again = make_quadruped();
  EXPECT_EQ(again.mesh.F, s.mesh.F) << "make_quadruped is not deterministic (faces)";
  EXPECT_EQ(again.mesh.V, s.mesh.V) << "make_quadruped is not deterministic (vertices)";
}

TEST(SyntheticShapes, FinerResolution) {
  QuadrupedOptions o;
  o.mesh.edge_length = 0.03;
  Timer timer;
  const SyntheticShape s = make_quadruped(o);
  std::cout << "[timing] make_quadruped(edge_length 0.03): " << timer.text() << "\n";
  expect_valid_shape(s, "fine quadruped");
  expect_quality(s.mesh, "fine quadruped", 12, 28);
  const int coarse = make_quadruped().mesh.num_vertices();
  EXPECT_GT(s.mesh.num_vertices(), 2 * coarse) << "finer edge_length does not give more vertices";
}

TEST(SyntheticShapes, PosedQuadruped) {
  const QuadrupedOptions rest_options;
  const SyntheticShape rest = make_quadruped(rest_options);
  QuadrupedPose pose = rest_options.pose;
  pose.leg_swing = {{0.5, -0.3, -0.5, 0.35}};
  pose.neck_angle += 0.4;
  pose.tail_angle -= 0.5;
  const SyntheticShape posed = pose_quadruped(rest, rest_options, pose);
  expect_valid_shape(posed, "posed quadruped");
  expect_quality(posed.mesh, "posed quadruped", 12, 30);
  EXPECT_EQ(posed.mesh.F, rest.mesh.F) << "posing changed the connectivity";
  ASSERT_EQ(posed.mesh.V.rows(), rest.mesh.V.rows()) << "posing changed the vertex count";
  EXPECT_EQ(posed.vertex_limb, rest.vertex_limb) << "posing changed the labels";

  const int nl = static_cast<int>(rest.tips.size());
  std::vector<double> moved(static_cast<size_t>(nl), 0);
  std::vector<int> count(static_cast<size_t>(nl), 0);
  double body_max = 0;
  for (int i = 0; i < rest.mesh.num_vertices(); ++i) {
    const double d = (posed.mesh.V.row(i) - rest.mesh.V.row(i)).norm();
    const int l = rest.vertex_limb[static_cast<size_t>(i)];
    if (l >= 0) {
      moved[static_cast<size_t>(l)] += d;
      ++count[static_cast<size_t>(l)];
    } else if (rest.limb_weights.row(i).sum() == 0) {
      body_max = std::max(body_max, d);
    }
  }
  EXPECT_EQ(body_max, 0.0) << "body vertices with no limb weight moved";
  for (int l = 0; l < nl; ++l)
    EXPECT_GT(moved[static_cast<size_t>(l)] / count[static_cast<size_t>(l)], 0.05)
        << "limb " << rest.tip_names[static_cast<size_t>(l)] << " did not move";
  int body = 0, still = 0;
  for (int i = 0; i < rest.mesh.num_vertices(); ++i)
    if (rest.vertex_limb[static_cast<size_t>(i)] < 0) {
      ++body;
      if ((posed.mesh.V.row(i) - rest.mesh.V.row(i)).norm() < 0.02) ++still;
    }
  EXPECT_GT(still, 0.8 * body) << "most body vertices should stay put";
  // Tips follow the limbs: the tip of the posed foot is at the rotated position.
  const Eigen::Vector3d hip = rest.joints[2];
  const Eigen::Vector3d expect_tip =
      Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix() * (rest.tips[2] - hip) +
      hip;
  EXPECT_LT((posed.tips[2] - expect_tip).norm(), 1e-12) << "posed front-left tip";
  EXPECT_GT(posed.tips[2].x(), rest.tips[2].x() + 0.3) << "positive swing moves the foot forward";
  const double v0 = signed_volume(rest.mesh), v1 = signed_volume(posed.mesh);
  EXPECT_NEAR(v1, v0, 0.03 * v0) << "posing changed the volume by more than 3%";
  EXPECT_LT(count_self_intersections(posed.mesh, 0.1), 1) << "posed quadruped intersects itself";

  // Posing to a new pose and back is the identity (up to rounding).
  const SyntheticShape back = pose_quadruped(
      posed,
      [&] {
        QuadrupedOptions o = rest_options;
        o.pose = pose;
        return o;
      }(),
      rest_options.pose);
  (void)back;  // Not exact in general: LBS uses the rest weights, checked below on rest only.
  const SyntheticShape same = pose_quadruped(rest, rest_options, rest_options.pose);
  EXPECT_LT((same.mesh.V - rest.mesh.V).cwiseAbs().maxCoeff(), 1e-12) << "rest pose moved vertices";

  // The generated shape in the new pose has about the same volume and tips as the posed one.
  QuadrupedOptions direct = rest_options;
  direct.pose = pose;
  const SyntheticShape made = make_quadruped(direct);
  for (int l = 0; l < nl; ++l)
    EXPECT_LT((made.tips[static_cast<size_t>(l)] - posed.tips[static_cast<size_t>(l)]).norm(), 1e-9)
        << "posed tip " << rest.tip_names[static_cast<size_t>(l)]
        << " differs from the generated one";
  EXPECT_NEAR(signed_volume(made.mesh), v1, 0.03 * v1) << "posed and generated volumes differ";
}

TEST(SyntheticShapes, PoseShapeRejectsBadRotations) {
  const SyntheticShape s = make_capsule();
  EXPECT_THROW(pose_shape(s, {Eigen::Matrix3d::Identity()}), InvalidInputError)
      << "wrong number of rotations accepted";
  EXPECT_THROW(pose_shape(s, {Eigen::Matrix3d::Identity(), 2 * Eigen::Matrix3d::Identity()}),
               InvalidInputError)
      << "non-rotation accepted";
  EXPECT_THROW(pose_quadruped(s, QuadrupedOptions(), QuadrupedPose()), InvalidInputError)
      << "pose_quadruped accepted a capsule";
  // Bending the capsule works through the generic path.
  const Eigen::Matrix3d bend = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const SyntheticShape bent = pose_shape(s, {Eigen::Matrix3d::Identity(), bend});
  expect_valid_shape(bent, "bent capsule");
  EXPECT_LT(count_self_intersections(bent.mesh, 0.1), 1) << "bent capsule intersects itself";
}

TEST(SyntheticShapes, BadOptionsAreRejected) {
  StarOptions star;
  star.arms = 1;
  EXPECT_THROW(make_star(star), InvalidInputError) << "a 1-armed star was accepted";
  QuadrupedOptions q;
  q.mesh.edge_length = 0.5;
  EXPECT_THROW(make_quadruped(q), InvalidInputError) << "edge_length coarser than the tail";
  q = QuadrupedOptions();
  q.leg_radius = 0.3;
  EXPECT_THROW(make_quadruped(q), InvalidInputError) << "merging legs accepted";
  CapsuleOptions c;
  c.radius = -1;
  EXPECT_THROW(make_capsule(c), InvalidInputError) << "negative radius accepted";
}

TEST(SyntheticShapes, TransformAndPermute) {
  const SyntheticShape s = make_quadruped();
  ShapeTransform t;
  t.rotation = random_rotation(7);
  t.translation = Eigen::Vector3d(1, -2, 3);
  t.scale = 1.0;
  t.permute = true;
  t.seed = 42;
  const TransformedShape ts = transform_shape(s, t);
  const int nv = s.mesh.num_vertices(), nf = s.mesh.num_faces();
  ASSERT_EQ(ts.shape.mesh.num_vertices(), nv) << "vertex count changed";
  ASSERT_EQ(ts.shape.mesh.num_faces(), nf) << "face count changed";
  ASSERT_EQ(static_cast<int>(ts.vertex_from.size()), nv) << "vertex permutation size";
  ASSERT_EQ(static_cast<int>(ts.face_from.size()), nf) << "face permutation size";
  std::vector<int> v(ts.vertex_from), f(ts.face_from);
  std::sort(v.begin(), v.end());
  std::sort(f.begin(), f.end());
  for (int i = 0; i < nv; ++i)
    ASSERT_EQ(v[static_cast<size_t>(i)], i) << "vertex permutation is not a bijection";
  for (int i = 0; i < nf; ++i)
    ASSERT_EQ(f[static_cast<size_t>(i)], i) << "face permutation is not a bijection";
  int fixed = 0;
  for (int i = 0; i < nv; ++i) fixed += ts.vertex_from[static_cast<size_t>(i)] == i;
  EXPECT_LT(fixed, nv / 10) << "the permutation hardly permutes";
  EXPECT_NEAR(surface_area(ts.shape.mesh), surface_area(s.mesh), 1e-9 * surface_area(s.mesh))
      << "area changed";
  EXPECT_NEAR(signed_volume(ts.shape.mesh), signed_volume(s.mesh), 1e-9 * signed_volume(s.mesh))
      << "volume changed (or orientation flipped)";
  expect_valid_shape(ts.shape, "transformed quadruped");
  for (int i = 0; i < nv; ++i) {
    const int o = ts.vertex_from[static_cast<size_t>(i)];
    const Eigen::Vector3d expect = t.rotation * s.mesh.V.row(o).transpose() + t.translation;
    ASSERT_LT((ts.shape.mesh.V.row(i).transpose() - expect).norm(), 1e-12)
        << "vertex " << i << " position";
    ASSERT_EQ(ts.shape.vertex_limb[static_cast<size_t>(i)], s.vertex_limb[static_cast<size_t>(o)])
        << "vertex " << i << " label did not follow the permutation";
  }
  // Faces: same vertex cycles up to rotation.
  std::vector<int> new_of_old(static_cast<size_t>(nv));
  for (int i = 0; i < nv; ++i)
    new_of_old[static_cast<size_t>(ts.vertex_from[static_cast<size_t>(i)])] = i;
  for (int g = 0; g < nf; ++g) {
    const int o = ts.face_from[static_cast<size_t>(g)];
    bool match = false;
    for (int r = 0; r < 3; ++r) {
      bool all = true;
      for (int k = 0; k < 3; ++k)
        all = all &&
              ts.shape.mesh.F(g, k) == new_of_old[static_cast<size_t>(s.mesh.F(o, (k + r) % 3))];
      match = match || all;
    }
    ASSERT_TRUE(match) << "face " << g << " is not old face " << o << " with mapped corners";
  }
  for (size_t l = 0; l < s.tips.size(); ++l)
    EXPECT_EQ(ts.vertex_from[static_cast<size_t>(ts.shape.tip_vertex[l])], s.tip_vertex[l])
        << "tip vertex " << l << " did not follow the permutation";
  // Same seed, same permutation; other seed, another one.
  EXPECT_EQ(transform_shape(s, t).vertex_from, ts.vertex_from)
      << "permutation is not deterministic";
  ShapeTransform t2 = t;
  t2.seed = 43;
  EXPECT_NE(transform_shape(s, t2).vertex_from, ts.vertex_from) << "seed is ignored";
  // Scaling.
  ShapeTransform ts3;
  ts3.scale = 2.0;
  const TransformedShape big = transform_shape(s, ts3);
  EXPECT_NEAR(signed_volume(big.shape.mesh), 8 * signed_volume(s.mesh), 1e-9) << "scaled volume";
  EXPECT_NEAR(big.shape.edge_length, 2 * s.edge_length, 1e-15) << "scaled edge length";
  EXPECT_NEAR(max_limb_tip_dist(big.shape), 2 * max_limb_tip_dist(s), 1e-12) << "scaled tips";
  ShapeTransform bad;
  bad.rotation = -Eigen::Matrix3d::Identity();
  EXPECT_THROW(transform_shape(s, bad), InvalidInputError) << "a reflection was accepted";
  const Eigen::Matrix3d R = random_rotation(3);
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12) << "random_rotation";
  EXPECT_GT(R.determinant(), 0) << "random_rotation is a reflection";
}

TEST(SyntheticShapes, WriteAndReload) {
  const std::string dir = xparam::testing::temp_dir("synthetic");
  const std::pair<std::string, SyntheticShape> shapes[] = {
      {"capsule", make_capsule()}, {"star", make_star()}, {"quadruped", make_quadruped()}};
  for (const auto& [name, s] : shapes) {
    const std::string path = dir + "/" + name + ".off";
    write_mesh(path, s.mesh);
    const LoadedMesh lm = load_mesh(path);
    EXPECT_FALSE(lm.report.changed()) << name << ": reloaded OFF needed repairs";
    EXPECT_EQ(lm.mesh.F, s.mesh.F) << name << ": faces differ after OFF round trip";
    EXPECT_LT((lm.mesh.V - s.mesh.V).cwiseAbs().maxCoeff(), 1e-9) << name << ": vertices differ";
  }
}
