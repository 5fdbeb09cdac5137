#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <random>

#include "common/errors.h"
#include "common/json_io.h"
#include "common/log.h"
#include "common/mesh_io.h"
#include "common/sha256.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "stages/skelmatch/skelmatch.h"
#include "test_support.h"

using namespace xparam;
using xparam::testing::run_command;
using xparam::testing::stage_binary;
using xparam::testing::temp_dir;
using xparam::testing::write_text;

namespace {

// ---- synthetic skeletons --------------------------------------------------------------------

struct Builder {
  Skeleton s;
  int add(const Eigen::Vector3d& p, double r) {
    SkeletonNode n;
    n.id = static_cast<int>(s.nodes.size());
    n.position = p;
    n.radius = r;
    s.nodes.push_back(n);
    return n.id;
  }
  // Adds `segments` nodes on the straight line from node `from` to `to`; returns the last one.
  int chain(int from, const Eigen::Vector3d& to, int segments, double r) {
    Eigen::Vector3d a = s.nodes[static_cast<size_t>(from)].position;
    int prev = from;
    for (int k = 1; k <= segments; ++k) {
      int v = add(a + (to - a) * (static_cast<double>(k) / segments), r);
      s.edges.push_back({prev, v});
      prev = v;
    }
    return prev;
  }
  // Gives every node a vertex count proportional to its radius (a tube's surface share) and
  // builds vertex_node, then the topology.
  Skeleton finish() {
    s.vertex_node.clear();
    for (auto& n : s.nodes) {
      int cnt = std::max(1, static_cast<int>(std::lround(n.radius * 200)));
      n.vertices.clear();
      for (int k = 0; k < cnt; ++k) {
        n.vertices.push_back(static_cast<int>(s.vertex_node.size()));
        s.vertex_node.push_back(n.id);
      }
    }
    s.mesh_vertices = static_cast<int>(s.vertex_node.size());
    rebuild_skeleton_topology(s);
    fill_vertex_coords(s);
    return s;
  }
  static void fill_vertex_coords(Skeleton& s) {
    s.vertex_branch.assign(s.vertex_node.size(), 0);
    s.vertex_coord.assign(s.vertex_node.size(), SkeletonCoordinate());
    for (size_t i = 0; i < s.vertex_node.size(); ++i) {
      int v = s.vertex_node[i];
      for (const auto& b : s.branches)
        for (size_t k = 0; k < b.nodes.size(); ++k)
          if (b.nodes[k] == v && s.vertex_coord[i].branch < 0) {
            s.vertex_coord[i].branch = b.id;
            s.vertex_coord[i].t = b.arc[k];
            s.vertex_coord[i].point = s.nodes[static_cast<size_t>(v)].position;
            s.vertex_branch[i] = b.id;
          }
    }
  }
};

// Named features of the quadruped.
struct Quadruped {
  Skeleton s;
  int head = -1, tail = -1, lf = -1, rf = -1, lb = -1, rb = -1, j1 = -1, j2 = -1;
  std::vector<int> features() const {
    std::vector<int> f{head, lf, rf, lb, rb, j1, j2};
    if (tail >= 0) f.push_back(tail);
    return f;
  }
};

struct QuadrupedShape {
  bool tail = true;
  bool symmetric = false;  // equal left/right legs
  int density = 1;         // segments multiplier
  double knee_bend = 0;    // forward displacement of the front knees (pose change)
};

// x forward, y left, z up. Body between the back junction j2 and the front junction j1; legs
// hang from the junctions, neck and head in front, tail behind.
Quadruped make_quadruped(const QuadrupedShape& q = QuadrupedShape()) {
  Builder b;
  Quadruped Q;
  const int d = q.density;
  Q.j2 = b.add({-1, 0, 0}, 0.3);
  Q.j1 = b.chain(Q.j2, {1, 0, 0}, 10 * d, 0.3);
  int neck = b.chain(Q.j1, {1.6, 0, 0.6}, 6 * d, 0.15);
  Q.head = b.chain(neck, {2.1, 0, 0.7}, 4 * d, 0.12);
  if (q.tail) Q.tail = b.chain(Q.j2, {-2.0, 0, 0.2}, 8 * d, 0.04);
  double len[4] = {1.0, 1.1, 0.9, 1.2};  // lf, rf, lb, rb
  if (q.symmetric) len[1] = len[0], len[3] = len[2];
  auto leg = [&](int from, double x, double y, double l, double bend) {
    int knee = b.chain(from, {x + 0.05 + bend, y, -0.5 * l}, 5 * d, 0.09);
    return b.chain(knee, {x + 0.1, y, -l}, 5 * d, 0.07);
  };
  Q.lf = leg(Q.j1, 1, 0.25, len[0], q.knee_bend);
  Q.rf = leg(Q.j1, 1, -0.25, len[1], q.knee_bend);
  Q.lb = leg(Q.j2, -1, 0.25, len[2], 0);
  Q.rb = leg(Q.j2, -1, -0.25, len[3], 0);
  Q.s = b.finish();
  return Q;
}

// Applies p -> scale * R * p + shift (R may be a reflection) and renumbers node `i` to
// perm[i]; rebuilds the topology.
Skeleton transform(const Skeleton& in, const Eigen::Matrix3d& R, double scale,
                   const Eigen::Vector3d& shift, const std::vector<int>& perm) {
  Skeleton s;
  s.nodes.resize(in.nodes.size());
  for (size_t i = 0; i < in.nodes.size(); ++i) {
    SkeletonNode n = in.nodes[i];
    n.id = perm[i];
    n.position = scale * (R * n.position) + shift;
    n.radius *= scale;
    s.nodes[static_cast<size_t>(perm[i])] = n;
  }
  for (const auto& e : in.edges)
    s.edges.push_back({perm[static_cast<size_t>(e[0])], perm[static_cast<size_t>(e[1])]});
  s.vertex_node = in.vertex_node;
  for (int& v : s.vertex_node) v = perm[static_cast<size_t>(v)];
  s.mesh_vertices = in.mesh_vertices;
  rebuild_skeleton_topology(s);
  Builder::fill_vertex_coords(s);
  return s;
}

std::vector<int> random_perm(size_t n, unsigned seed) {
  std::vector<int> p(n);
  std::iota(p.begin(), p.end(), 0);
  std::mt19937 rng(seed);
  std::shuffle(p.begin(), p.end(), rng);
  return p;
}

Eigen::Matrix3d some_rotation() {
  return (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()) *
          Eigen::AngleAxisd(-1.9, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

const FeaturePair* find_pair(const SkeletonMatch& m, int source) {
  for (const auto& p : m.pairs)
    if (p.source == source) return &p;
  return nullptr;
}

// Expects source feature f to be paired with target node `expected`.
void expect_pair(const SkeletonMatch& m, int f, int expected, const std::string& name) {
  const FeaturePair* p = find_pair(m, f);
  ASSERT_NE(p, nullptr) << name << " (source node " << f << ") is unmatched";
  EXPECT_EQ(p->target, expected) << name << " (source node " << f << ") matched target node "
                                 << p->target << " instead of " << expected;
}

std::string pairs_str(const SkeletonMatch& m) {
  std::string s;
  for (const auto& p : m.pairs)
    s += std::to_string(p.source) + "->" + std::to_string(p.target) + " ";
  return s;
}

}  // namespace

// ---- quality bars ---------------------------------------------------------------------------

TEST(Skelmatch, IdentityUnderRotationScaleAndRenumbering) {
  Quadruped Q = make_quadruped();
  std::vector<int> perm = random_perm(Q.s.nodes.size(), 7);
  const Eigen::Matrix3d R = some_rotation();
  const double scale = 3.7;
  const Eigen::Vector3d shift(10, -4, 2);
  Skeleton T = transform(Q.s, R, scale, shift, perm);
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, T, nullptr);
  const char* names[] = {"head", "lf", "rf", "lb", "rb", "j1", "j2", "tail"};
  std::vector<int> f = Q.features();
  for (size_t i = 0; i < f.size(); ++i)
    expect_pair(m, f[i], perm[static_cast<size_t>(f[i])], names[i]);
  EXPECT_EQ(m.pairs.size(), f.size()) << pairs_str(m);
  EXPECT_TRUE(m.unmatched_source.empty());
  EXPECT_TRUE(m.unmatched_target.empty());
  for (const auto& p : m.pairs) EXPECT_GT(p.confidence, 0.5) << p.source;
  // Dense map: every node lands on its counterpart, both ways.
  ASSERT_EQ(m.source_to_target.size(), Q.s.nodes.size());
  ASSERT_EQ(m.target_to_source.size(), T.nodes.size());
  for (size_t v = 0; v < Q.s.nodes.size(); ++v) {
    Eigen::Vector3d expected = T.nodes[static_cast<size_t>(perm[v])].position;
    EXPECT_LT((m.source_to_target[v].point - expected).norm(), 1e-6 * scale) << "node " << v;
    const SkeletonPoint& sp = m.source_to_target[v];
    EXPECT_LT((T.point_at(sp.branch, sp.t) - sp.point).norm(), 1e-9 * scale) << "node " << v;
    Eigen::Vector3d back = m.target_to_source[static_cast<size_t>(perm[v])].point;
    EXPECT_LT((back - Q.s.nodes[v].position).norm(), 1e-6) << "node " << v;
  }
  // Continuous coordinates: halfway along each branch.
  for (const auto& b : Q.s.branches) {
    SkeletonCoordinate c;
    c.branch = b.id;
    c.t = 0.37 * b.length;
    Eigen::Vector3d expected = scale * (R * Q.s.point_at(b.id, c.t)) + shift;
    EXPECT_LT((map_source_coordinate(m, Q.s, c) - expected).norm(), 1e-6 * scale);
  }
}

TEST(Skelmatch, MissingTailIsReportedUnmatched) {
  Quadruped Q = make_quadruped();
  QuadrupedShape nt;
  nt.tail = false;
  Quadruped P = make_quadruped(nt);
  std::vector<int> perm = random_perm(P.s.nodes.size(), 11);
  Skeleton T = transform(P.s, some_rotation(), 0.5, Eigen::Vector3d(1, 2, 3), perm);
  auto id = [&](int v) { return perm[static_cast<size_t>(v)]; };
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, T, nullptr);
  expect_pair(m, Q.head, id(P.head), "head");
  expect_pair(m, Q.lf, id(P.lf), "lf");
  expect_pair(m, Q.rf, id(P.rf), "rf");
  expect_pair(m, Q.lb, id(P.lb), "lb");
  expect_pair(m, Q.rb, id(P.rb), "rb");
  expect_pair(m, Q.j1, id(P.j1), "j1");
  expect_pair(m, Q.j2, id(P.j2), "j2");
  EXPECT_EQ(find_pair(m, Q.tail), nullptr) << "the tail was matched: " << pairs_str(m);
  ASSERT_EQ(m.unmatched_source, std::vector<int>{Q.tail});
  EXPECT_TRUE(m.unmatched_target.empty());
  ASSERT_EQ(m.unmatched_source_detail.size(), 1u);
  const UnmatchedFeature& u = m.unmatched_source_detail[0];
  EXPECT_EQ(u.kind, "terminal");
  EXPECT_EQ(u.nearest_matched_node, Q.j2);  // the tail hangs from the back junction
  EXPECT_EQ(u.nearest_pair_node, Q.j2);
  EXPECT_LT((u.maps_to.point - T.nodes[static_cast<size_t>(id(P.j2))].position).norm(), 1e-9);
  // Every tail node takes the back junction's image (thesis: nearest node with a partner).
  for (size_t v = 0; v < Q.s.nodes.size(); ++v)
    if (Q.s.nodes[v].position.x() < -1.0001 && Q.s.nodes[v].position.z() > -0.01) {
      EXPECT_LT((m.source_to_target[v].point - u.maps_to.point).norm(), 1e-9) << v;
    }
}

TEST(Skelmatch, LeftAndRightAreDistinguished) {
  QuadrupedShape sym;
  sym.symmetric = true;  // intrinsically the left and right legs are indistinguishable
  Quadruped Q = make_quadruped(sym);
  std::vector<int> perm = random_perm(Q.s.nodes.size(), 3);
  auto id = [&](int v) { return perm[static_cast<size_t>(v)]; };
  for (double angle : {0.3, 2.0, -2.8}) {
    Eigen::Matrix3d R =
        Eigen::AngleAxisd(angle, Eigen::Vector3d(0.2, -1, 0.5).normalized()).toRotationMatrix();
    Skeleton T = transform(Q.s, R, 2.0, Eigen::Vector3d::Zero(), perm);
    SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, T, nullptr);
    SCOPED_TRACE("rotated copy, angle " + std::to_string(angle));
    expect_pair(m, Q.lf, id(Q.lf), "left front");
    expect_pair(m, Q.rf, id(Q.rf), "right front");
    expect_pair(m, Q.lb, id(Q.lb), "left back");
    expect_pair(m, Q.rb, id(Q.rb), "right back");
    // The intrinsic terms alone cannot decide: the orientation term must be what does.
    EXPECT_GT(m.score.value("orientation_agreement", 0.0), 0.99);
  }
  // A mirror image: its (former) right legs now lie on the left and must receive ours.
  Eigen::Matrix3d M = Eigen::Vector3d(1, -1, 1).asDiagonal();
  Skeleton T = transform(Q.s, some_rotation() * M, 1.0, Eigen::Vector3d::Zero(), perm);
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, T, nullptr);
  SCOPED_TRACE("mirror image");
  expect_pair(m, Q.lf, id(Q.rf), "left front");
  expect_pair(m, Q.rf, id(Q.lf), "right front");
  expect_pair(m, Q.lb, id(Q.rb), "left back");
  expect_pair(m, Q.rb, id(Q.lb), "right back");
  expect_pair(m, Q.head, id(Q.head), "head");
  expect_pair(m, Q.tail, id(Q.tail), "tail");

  // Without the extrinsic term the electors cannot tell left from right: their vote on the
  // left front leg is split; with it the vote is decisive.
  SkelmatchOptions blind;
  blind.orientation_weight = 0;
  const FeaturePair* p = find_pair(m, Q.lf);
  ASSERT_NE(p, nullptr);
  EXPECT_GT(p->confidence, 0.9);
  SkeletonMatch mb = run_skelmatch(blind, Q.s, T, nullptr);
  p = find_pair(mb, Q.lf);
  ASSERT_NE(p, nullptr);
  EXPECT_LT(p->confidence, 0.6);
}

TEST(Skelmatch, ToleratesAPoseChange) {
  QuadrupedShape sym;
  sym.symmetric = true;
  Quadruped Q = make_quadruped(sym);
  QuadrupedShape bent = sym;
  bent.knee_bend = 0.35;  // front knees forward
  Quadruped P = make_quadruped(bent);
  std::vector<int> perm = random_perm(P.s.nodes.size(), 5);
  auto id = [&](int v) { return perm[static_cast<size_t>(v)]; };
  Skeleton T = transform(P.s, some_rotation(), 1.3, Eigen::Vector3d(0, 0, 1), perm);
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, T, nullptr);
  expect_pair(m, Q.lf, id(P.lf), "left front");
  expect_pair(m, Q.rf, id(P.rf), "right front");
  expect_pair(m, Q.lb, id(P.lb), "left back");
  expect_pair(m, Q.rb, id(P.rb), "right back");
  expect_pair(m, Q.head, id(P.head), "head");
  expect_pair(m, Q.tail, id(P.tail), "tail");
}

TEST(Skelmatch, SpuriousShortBranchIsLeftUnmatched) {
  Quadruped Q = make_quadruped();
  // Target: the same animal with a small horn on the head and a short spur on the body.
  Builder b;
  b.s = Q.s;
  b.s.terminals.clear();
  int mid = -1;
  for (size_t v = 0; v < b.s.nodes.size(); ++v)
    if (std::abs(b.s.nodes[v].position.x() - 0.0) < 1e-9 &&
        std::abs(b.s.nodes[v].position.z()) < 1e-9)
      mid = static_cast<int>(v);
  ASSERT_GE(mid, 0);
  int horn_base = Q.head;
  for (size_t v = 0; v < b.s.nodes.size(); ++v)  // a head node two steps from the tip
    if ((b.s.nodes[v].position - Eigen::Vector3d(1.975, 0, 0.675)).norm() < 1e-6)
      horn_base = static_cast<int>(v);
  int horn = b.chain(horn_base, {2.0, 0.05, 0.85}, 2, 0.02);
  int spur = b.chain(mid, {0.0, 0.0, 0.38}, 1, 0.03);
  Skeleton T = b.finish();
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, T, nullptr);
  expect_pair(m, Q.head, Q.head, "head");
  expect_pair(m, Q.tail, Q.tail, "tail");
  expect_pair(m, Q.lf, Q.lf, "lf");
  expect_pair(m, Q.rf, Q.rf, "rf");
  expect_pair(m, Q.lb, Q.lb, "lb");
  expect_pair(m, Q.rb, Q.rb, "rb");
  EXPECT_NE(std::find(m.unmatched_target.begin(), m.unmatched_target.end(), horn),
            m.unmatched_target.end());
  EXPECT_NE(std::find(m.unmatched_target.begin(), m.unmatched_target.end(), spur),
            m.unmatched_target.end());
}

// A cartoon (long heavy head, arms as long as the head, short legs) against a man (short heavy
// head, long arms hanging down with three fingers per hand, long legs): intrinsically the
// cartoon's head looks like an arm. The man's head must not count as a spur of his arm (it is
// short but heavy), and the finger clusters must act as hands.
TEST(Skelmatch, CartoonHeadMatchesHeadNotAFinger) {
  // y up, z forward; the figures' left is +x.
  Builder c;
  const int cp = c.add({0, 0, 0}, 0.25);
  const int cn = c.chain(cp, {0, 0.8, 0}, 8, 0.25);
  const int chead = c.chain(cn, {0, 1.6, 0}, 8, 0.3);
  const int chand_l = c.chain(cn, {0.7, 0.8, 0.3}, 7, 0.08);
  const int chand_r = c.chain(cn, {-0.7, 0.8, 0.3}, 7, 0.08);
  const int cfoot_l = c.chain(cp, {0.2, -0.6, 0.05}, 6, 0.12);
  const int cfoot_r = c.chain(cp, {-0.2, -0.6, 0.05}, 6, 0.12);
  const Skeleton cartoon = c.finish();

  Builder m;
  const int mp = m.add({0, 0, 0}, 0.2);
  const int mn = m.chain(mp, {0, 1, 0}, 10, 0.2);
  const int mhead = m.chain(mn, {0, 1.3, 0.05}, 5, 0.3);
  std::vector<int> fingers_l, fingers_r;
  for (double side : {1.0, -1.0}) {
    const int shoulder = m.chain(mn, {0.3 * side, 0.95, 0}, 3, 0.06);
    const int hand = m.chain(shoulder, {0.35 * side, 0.1, 0.05}, 9, 0.06);
    const Eigen::Vector3d h = m.s.nodes[static_cast<size_t>(hand)].position;
    for (const Eigen::Vector3d& d :
         {Eigen::Vector3d(0.02 * side, -0.06, 0), Eigen::Vector3d(0, -0.07, 0.02),
          Eigen::Vector3d(-0.02 * side, -0.06, 0)})
      (side > 0 ? fingers_l : fingers_r).push_back(m.chain(hand, h + d, 2, 0.015));
  }
  const int mfoot_l = m.chain(mp, {0.15, -1.3, 0.05}, 13, 0.1);
  const int mfoot_r = m.chain(mp, {-0.15, -1.3, 0.05}, 13, 0.1);
  const Skeleton man = m.finish();

  // Rotated, scaled and renumbered: the man lies down.
  std::vector<int> perm = random_perm(man.nodes.size(), 29);
  auto id = [&](int v) { return perm[static_cast<size_t>(v)]; };
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Skeleton T = transform(man, R, 0.7, Eigen::Vector3d(1, 2, 3), perm);
  const SkeletonMatch r = run_skelmatch(SkelmatchOptions(), cartoon, T, nullptr);
  SCOPED_TRACE("pairs: " + pairs_str(r));
  expect_pair(r, chead, id(mhead), "the cartoon's head");
  auto expect_into = [&](int source, const std::vector<int>& targets, const std::string& name) {
    const FeaturePair* p = find_pair(r, source);
    ASSERT_NE(p, nullptr) << name << " (source node " << source << ") is unmatched";
    std::vector<int> ids;
    for (int t : targets) ids.push_back(id(t));
    EXPECT_NE(std::find(ids.begin(), ids.end(), p->target), ids.end())
        << name << " (source node " << source << ") matched target node " << p->target
        << ", not a finger of the man's corresponding hand";
  };
  expect_into(chand_l, fingers_l, "the cartoon's left hand");
  expect_into(chand_r, fingers_r, "the cartoon's right hand");
  expect_pair(r, cfoot_l, id(mfoot_l), "the cartoon's left foot");
  expect_pair(r, cfoot_r, id(mfoot_r), "the cartoon's right foot");
}

// ---- manual pairs ---------------------------------------------------------------------------

TEST(Skelmatch, ManualPairsArePinnedAndCompleted) {
  Quadruped Q = make_quadruped();
  std::vector<int> perm = random_perm(Q.s.nodes.size(), 19);
  auto id = [&](int v) { return perm[static_cast<size_t>(v)]; };
  const Eigen::Matrix3d R = some_rotation();
  Skeleton T = transform(Q.s, R, 2.0, Eigen::Vector3d::Zero(), perm);
  // Pin left front -> right front by ids, and the tail by 3D points near the tips.
  json doc = json::parse(R"({"pairs": [{"source": 0, "target": 0}], "auto_complete": true})");
  doc["pairs"][0]["source"] = Q.lf;
  doc["pairs"][0]["target"] = id(Q.rf);
  Eigen::Vector3d tip =
      Q.s.nodes[static_cast<size_t>(Q.tail)].position + Eigen::Vector3d(0.01, 0.02, 0);
  Eigen::Vector3d ttip = 2.0 * (R * tip);
  doc["pairs"].push_back({{"source_point", {tip.x(), tip.y(), tip.z()}},
                          {"target_point", {ttip.x(), ttip.y(), ttip.z()}}});
  ManualPairs manual = manual_pairs_from_json(doc, "pins.json");
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, T, &manual);
  const FeaturePair* p = find_pair(m, Q.lf);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->target, id(Q.rf));
  EXPECT_EQ(p->origin, "manual");
  p = find_pair(m, Q.tail);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->target, id(Q.tail));
  EXPECT_EQ(p->origin, "manual");
  expect_pair(m, Q.head, id(Q.head), "head");
  expect_pair(m, Q.lb, id(Q.lb), "lb");
  expect_pair(m, Q.rb, id(Q.rb), "rb");

  // Without auto completion only the pins are pairs.
  doc["auto_complete"] = false;
  manual = manual_pairs_from_json(doc, "pins.json");
  m = run_skelmatch(SkelmatchOptions(), Q.s, T, &manual);
  EXPECT_EQ(m.pairs.size(), 2u);
  EXPECT_EQ(m.source_to_target.size(), Q.s.nodes.size());
}

TEST(Skelmatch, ManualPairsAreValidated) {
  Quadruped Q = make_quadruped();
  auto expect_bad = [&](const std::string& text, const std::string& needle) {
    try {
      ManualPairs m = manual_pairs_from_json(json::parse(text), "pins.json");
      run_skelmatch(SkelmatchOptions(), Q.s, Q.s, &m);
      FAIL() << "accepted " << text;
    } catch (const InvalidInputError& e) {
      std::string msg = e.what();
      EXPECT_NE(msg.find("pins.json"), std::string::npos) << msg;
      EXPECT_NE(msg.find(needle), std::string::npos) << "'" << needle << "' not in: " << msg;
    }
  };
  expect_bad(R"([1, 2])", "object");
  expect_bad(R"({"pair": []})", "unknown field");
  expect_bad(R"({"pairs": [{"source": 1}]})", "target");
  expect_bad(R"({"pairs": [{"source": 1, "source_point": [0,0,0], "target": 2}]})", "exactly one");
  expect_bad(R"({"pairs": [{"source": 1, "target_point": [0, 0]}]})", "3 numbers");
  expect_bad(R"({"pairs": [{"source": 100000, "target": 0}]})", "out of range");
  expect_bad(R"({"pairs": [{"source": 1, "target": 0}]})", "not a terminal or junction");
  const std::string lf = std::to_string(Q.lf), rf = std::to_string(Q.rf);
  expect_bad(R"({"pairs": [{"source": )" + lf + R"(, "target": )" + lf + R"(}, {"source": )" + lf +
                 R"(, "target": )" + rf + "}]}",
             "both use source node");
  expect_bad(R"({"pairs": [], "auto_complete": 1})", "auto_complete");
}

// ---- JSON -----------------------------------------------------------------------------------

TEST(SkeletonMatchJson, RoundTripAndValidation) {
  QuadrupedShape nt;
  nt.tail = false;
  Quadruped Q = make_quadruped(), P = make_quadruped(nt);
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, P.s, nullptr);
  json doc = skeleton_match_to_json(m);
  EXPECT_EQ(doc["schema"], "xparam.match/1");
  // Through text, as a file would.
  json back_doc = parse_json_document(format_json(doc), "m.json", "match", kMatchSchemaMajor);
  SkeletonMatch back = skeleton_match_from_json(back_doc, "m.json", Q.s, P.s);
  ASSERT_EQ(back.pairs.size(), m.pairs.size());
  for (size_t i = 0; i < m.pairs.size(); ++i) {
    EXPECT_EQ(back.pairs[i].source, m.pairs[i].source);
    EXPECT_EQ(back.pairs[i].target, m.pairs[i].target);
    EXPECT_DOUBLE_EQ(back.pairs[i].confidence, m.pairs[i].confidence);
    EXPECT_EQ(back.pairs[i].origin, m.pairs[i].origin);
    EXPECT_EQ(back.pairs[i].kind, m.pairs[i].kind);
  }
  EXPECT_EQ(back.unmatched_source, m.unmatched_source);
  EXPECT_EQ(back.unmatched_target, m.unmatched_target);
  ASSERT_EQ(back.unmatched_source_detail.size(), m.unmatched_source_detail.size());
  ASSERT_EQ(back.source_to_target.size(), m.source_to_target.size());
  for (size_t v = 0; v < m.source_to_target.size(); ++v) {
    EXPECT_EQ(back.source_to_target[v].branch, m.source_to_target[v].branch);
    EXPECT_DOUBLE_EQ(back.source_to_target[v].t, m.source_to_target[v].t);
  }
  EXPECT_EQ(format_json(skeleton_match_to_json(back)), format_json(doc));

  auto expect_bad = [&](json d, const std::string& needle) {
    try {
      skeleton_match_from_json(d, "m.json", Q.s, P.s);
      FAIL() << "accepted a bad document (expected '" << needle << "')";
    } catch (const InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("m.json"), std::string::npos) << e.what();
    }
  };
  json d = doc;
  d["pairs"][0]["source"] = 100000;
  expect_bad(d, "out of range");
  d = doc;
  d["pairs"][0]["confidence"] = 1.5;
  expect_bad(d, "confidence");
  d = doc;
  d["pairs"][1]["source"] = d["pairs"][0]["source"];
  expect_bad(d, "paired twice");
  d = doc;
  d["source_to_target"]["t"].erase(0);
  expect_bad(d, "one entry per node");
  d = doc;
  d["target_to_source"]["branch"][3] = 999;
  expect_bad(d, "out of range");
  d = doc;
  d["source"]["nodes"] = 3;
  expect_bad(d, "was made for a source skeleton");
  d = doc;
  d.erase("pairs");
  expect_bad(d, "pairs");
  // Swapped skeletons are refused (node counts differ).
  EXPECT_THROW(skeleton_match_from_json(doc, "m.json", P.s, Q.s), InvalidInputError);
}

TEST(Skelmatch, Deterministic) {
  Quadruped Q = make_quadruped();
  Skeleton T = transform(Q.s, some_rotation(), 1.0, Eigen::Vector3d::Zero(),
                         random_perm(Q.s.nodes.size(), 2));
  std::string a =
      format_json(skeleton_match_to_json(run_skelmatch(SkelmatchOptions(), Q.s, T, nullptr)));
  std::string b =
      format_json(skeleton_match_to_json(run_skelmatch(SkelmatchOptions(), Q.s, T, nullptr)));
  EXPECT_EQ(a, b);
}

TEST(Skelmatch, MillisecondsForHundredsOfNodes) {
  QuadrupedShape big;
  big.density = 6;  // ~ 400 nodes
  Quadruped Q = make_quadruped(big);
  // A few extra short branches on both sides make the search work.
  Builder b;
  b.s = Q.s;
  for (int k = 0; k < 4; ++k) {
    int base = 3 + 7 * k;
    Eigen::Vector3d p = b.s.nodes[static_cast<size_t>(base)].position;
    b.chain(base, p + Eigen::Vector3d(0.02 * k, 0.1, 0.35), 3, 0.03);
  }
  Skeleton S = b.finish();
  Skeleton T = transform(Q.s, some_rotation(), 1.0, Eigen::Vector3d::Zero(),
                         random_perm(Q.s.nodes.size(), 9));
  ASSERT_GT(S.nodes.size(), 350u);
  Stopwatch w;
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), S, T, nullptr);
  double sec = w.seconds();
  std::cout << "[ timing ] " << S.nodes.size() << " x " << T.nodes.size() << " nodes, "
            << S.terminals.size() << " x " << T.terminals.size() << " terminals: " << sec * 1000
            << " ms" << std::endl;
  EXPECT_LT(sec, 0.5);
  EXPECT_EQ(m.score.value("search_complete", false), true);
}

// ---- CLI ------------------------------------------------------------------------------------

namespace {
std::string write_skeleton(const std::string& dir, const std::string& name, const Skeleton& s,
                           const std::string& mesh_sha) {
  json doc = skeleton_to_json(s);
  Provenance prov("test", json::object());
  if (!mesh_sha.empty()) prov.add_input("mesh", "mesh.off", mesh_sha);
  doc["provenance"] = prov.to_json();
  std::string path = dir + "/" + name;
  write_json_document(path, doc);
  return path;
}
}  // namespace

TEST(SkelmatchCli, WritesAMatchAndChecksMeshes) {
  std::string bin = stage_binary("skelmatch");
  if (!std::filesystem::exists(bin)) GTEST_SKIP() << "no " << bin;
  std::string dir = temp_dir("skelmatch_cli");
  Quadruped Q = make_quadruped();
  Skeleton T = transform(Q.s, some_rotation(), 1.0, Eigen::Vector3d::Zero(),
                         random_perm(Q.s.nodes.size(), 4));
  std::string cube = dir + "/cube.off";
  write_mesh(cube, xparam::testing::unit_cube());
  std::string s_path = write_skeleton(dir, "s.skel.json", Q.s, "");
  std::string t_path = write_skeleton(dir, "t.skel.json", T, std::string(64, '0'));
  std::string out = dir + "/m.json";
  std::string log;
  ASSERT_EQ(
      run_command(bin + " -q --source " + s_path + " --target " + t_path + " --out " + out, &log),
      0)
      << log;
  json doc = read_json_document(out, "match", kMatchSchemaMajor);
  SkeletonMatch m = skeleton_match_from_json(doc, out, Q.s, T);
  EXPECT_EQ(m.pairs.size(), Q.features().size());
  EXPECT_NE(provenance_input_hash(doc, "source_skeleton"), "");
  EXPECT_NE(provenance_input_hash(doc, "target_skeleton"), "");
  // Manual pairs file.
  std::string pins = write_text(dir, "pins.json",
                                "{\"pairs\": [{\"source\": " + std::to_string(Q.head) +
                                    ", \"target_point\": [0, 0, 0]}], \"auto_complete\": true}");
  ASSERT_EQ(run_command(bin + " -q --source " + s_path + " --target " + t_path + " --manual " +
                            pins + " --out " + out,
                        &log),
            0)
      << log;
  EXPECT_NE(provenance_input_hash(read_json_document(out, "match", 1), "manual"), "");
  // The target skeleton records a different mesh: exit 3 naming the skeleton.
  EXPECT_EQ(run_command(bin + " -q --source " + s_path + " --target " + t_path + " --target-mesh " +
                            cube + " --out " + out,
                        &log),
            3)
      << log;
  EXPECT_NE(log.find("different mesh"), std::string::npos) << log;
  // The source skeleton has no mesh hash but its vertex count differs from the cube's: exit 3.
  EXPECT_EQ(run_command(bin + " -q --source " + s_path + " --target " + t_path + " --source-mesh " +
                            cube + " --out " + out,
                        &log),
            3)
      << log;
  EXPECT_NE(log.find("vertices"), std::string::npos) << log;
  // Bad manual file.
  std::string bad = write_text(dir, "bad.json", "{\"pairs\": [{\"source\": 1}]}");
  EXPECT_EQ(run_command(bin + " -q --source " + s_path + " --target " + t_path + " --manual " +
                            bad + " --out " + out,
                        &log),
            3)
      << log;
  EXPECT_EQ(run_command(bin + " --source " + s_path + " --out " + out, &log), 2) << log;
}

// ---- real skeletons with ground truth -------------------------------------------------------

namespace {

// The terminal branch of terminal `t` and its nodes without the far end.
std::vector<int> terminal_branch_nodes(const Skeleton& s, int t) {
  for (const auto& b : s.branches) {
    if (b.nodes.front() == t) return std::vector<int>(b.nodes.begin(), b.nodes.end() - 1);
    if (b.nodes.back() == t) return std::vector<int>(b.nodes.begin() + 1, b.nodes.end());
  }
  return {};
}

struct ExpectedPair {
  int source, target;
  double share;  // fraction of the source region's vertices landing in the target's region
  int vertices;
};

// Tosca same-class meshes share vertex indices (vertex i <-> i): each source terminal's region
// (the vertices of the nodes of its terminal branch, via vertex_node) votes, vertex by vertex,
// for the target terminal whose region holds the same vertex.
std::vector<ExpectedPair> ground_truth_pairs(const Skeleton& S, const Skeleton& T) {
  std::vector<int> t_region(T.nodes.size(), -1);
  for (int t : T.terminals)
    for (int v : terminal_branch_nodes(T, t)) t_region[static_cast<size_t>(v)] = t;
  std::vector<ExpectedPair> out;
  for (int s : S.terminals) {
    std::vector<char> in(S.nodes.size(), 0);
    for (int v : terminal_branch_nodes(S, s)) in[static_cast<size_t>(v)] = 1;
    std::map<int, int> votes;
    int n = 0;
    for (size_t i = 0; i < S.vertex_node.size() && i < T.vertex_node.size(); ++i) {
      if (!in[static_cast<size_t>(S.vertex_node[i])]) continue;
      ++n;
      int t = t_region[static_cast<size_t>(T.vertex_node[i])];
      if (t >= 0) ++votes[t];
    }
    int best = -1, best_v = 0;
    for (const auto& [t, v] : votes)
      if (v > best_v) best = t, best_v = v;
    if (best >= 0) out.push_back({s, best, static_cast<double>(best_v) / n, n});
  }
  return out;
}

void check_against_ground_truth(const std::string& a, const std::string& b) {
  std::string ma = xparam::testing::shared_data("tosca/" + a + ".off");
  std::string mb = xparam::testing::shared_data("tosca/" + b + ".off");
  if (ma.empty() || mb.empty()) GTEST_SKIP() << "../shared/data/tosca is missing";
  std::string bin = stage_binary("skeletonize");
  if (!std::filesystem::exists(bin)) GTEST_SKIP() << "no " << bin;
  std::string dir = temp_dir("skelmatch_gt");
  std::string sa = dir + "/" + a + ".skel.json", sb = dir + "/" + b + ".skel.json", log;
  ASSERT_EQ(run_command(bin + " -q --mesh " + ma + " --out " + sa + " & " + bin + " -q --mesh " +
                            mb + " --out " + sb + "; wait",
                        &log),
            0)
      << log;
  ASSERT_TRUE(std::filesystem::exists(sa) && std::filesystem::exists(sb)) << log;
  Skeleton S = skeleton_from_json(read_json_document(sa, "skeleton", kSkeletonSchemaMajor), sa);
  Skeleton T = skeleton_from_json(read_json_document(sb, "skeleton", kSkeletonSchemaMajor), sb);
  Stopwatch w;
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), S, T, nullptr);
  std::cout << "[ " << a << " -> " << b << " ] " << S.nodes.size() << " x " << T.nodes.size()
            << " nodes, " << S.terminals.size() << " x " << T.terminals.size() << " terminals, "
            << w.seconds() * 1000 << " ms: " << pairs_str(m) << std::endl;
  int checked = 0;
  for (const ExpectedPair& e : ground_truth_pairs(S, T)) {
    if (e.share < 0.6 || e.vertices < 20) continue;  // no clear ground truth for this terminal
    ++checked;
    const FeaturePair* p = find_pair(m, e.source);
    ASSERT_NE(p, nullptr) << a << " terminal " << e.source << " is unmatched; ground truth says "
                          << b << " terminal " << e.target << " (" << 100 * e.share << "% of "
                          << e.vertices << " vertices)";
    EXPECT_EQ(p->target, e.target)
        << a << " terminal " << e.source << " matched " << p->target << "; ground truth says "
        << e.target << " (" << 100 * e.share << "% of " << e.vertices << " vertices)";
  }
  EXPECT_GE(checked, 6) << "too few terminals with a clear ground truth";
}

}  // namespace

TEST(SkelmatchGroundTruth, ToscaWolf0Wolf1) { check_against_ground_truth("wolf0", "wolf1"); }
TEST(SkelmatchGroundTruth, ToscaHorse0Horse5) { check_against_ground_truth("horse0", "horse5"); }

// ---- cross-species examples (examples/data) --------------------------------------------------

namespace {

// The skeleton of examples/data/<name>.off by xparam-skeletonize (default parameters), computed
// once per test run. Null (with the reason in *why) when the mesh or the binary is missing.
const Skeleton* example_skeleton(const std::string& name, std::string* why) {
  static std::map<std::string, Skeleton> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return &it->second;
  const std::string mesh = xparam::testing::example_mesh(name + ".off");
  if (mesh.empty()) {
    *why = "examples/data/" + name + ".off is missing (scripts/fetch-examples.sh)";
    return nullptr;
  }
  const std::string bin = stage_binary("skeletonize");
  if (!std::filesystem::exists(bin)) {
    *why = "no " + bin;
    return nullptr;
  }
  static const std::string dir = temp_dir("skelmatch_examples");
  const std::string out = dir + "/" + name + ".skel.json";
  std::string log;
  if (run_command(bin + " -q --mesh " + mesh + " --out " + out, &log) != 0) {
    *why = "xparam-skeletonize failed on " + mesh + ": " + log;
    return nullptr;
  }
  Skeleton s = skeleton_from_json(read_json_document(out, "skeleton", kSkeletonSchemaMajor), out);
  return &cache.emplace(name, std::move(s)).first->second;
}

// Terminals of a skeleton classified by the way its mesh is modelled (`up`, `front`: unit axes
// of the figure; its left is up x front): feet are the terminals in the lowest quarter of the
// terminals' height range, split into front / back by the middle of the feet's forward range
// and into left / right by the middle of the side range of each of these two sets. Of the
// others, the head is the highest (biped) or foremost (quadruped) one, the tail the hindmost.
struct Body {
  Eigen::Vector3d up, front;
  const Skeleton* s = nullptr;
  std::map<int, std::string> part;  // terminal -> "head", "tail", "front-left foot", ...
  int head = -1, tail = -1;
};

Body classify(const Skeleton& s, const Eigen::Vector3d& up, const Eigen::Vector3d& front,
              bool biped) {
  Body b;
  b.up = up;
  b.front = front;
  b.s = &s;
  const Eigen::Vector3d left = up.cross(front);
  auto pos = [&](int v) { return s.nodes[static_cast<size_t>(v)].position; };
  auto mid = [&](const std::vector<int>& vs, const Eigen::Vector3d& axis) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int v : vs) {
      lo = std::min(lo, pos(v).dot(axis));
      hi = std::max(hi, pos(v).dot(axis));
    }
    return 0.5 * (lo + hi);
  };
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int t : s.terminals) {
    lo = std::min(lo, pos(t).dot(up));
    hi = std::max(hi, pos(t).dot(up));
  }
  std::vector<int> feet, others;
  for (int t : s.terminals) (pos(t).dot(up) < lo + 0.25 * (hi - lo) ? feet : others).push_back(t);
  std::vector<int> front_feet, back_feet;
  const double fmid = mid(feet, front);
  for (int t : feet) ((biped || pos(t).dot(front) > fmid) ? front_feet : back_feet).push_back(t);
  for (const auto* set : {&front_feet, &back_feet}) {
    const double smid = mid(*set, left);
    for (int t : *set)
      b.part[t] = std::string(biped                ? ""
                              : set == &front_feet ? "front-"
                                                   : "back-") +
                  (pos(t).dot(left) > smid ? "left foot" : "right foot");
  }
  const Eigen::Vector3d key = biped ? up : front;
  for (int t : others) {
    if (b.head < 0 || pos(t).dot(key) > pos(b.head).dot(key)) b.head = t;
    if (b.tail < 0 || pos(t).dot(front) < pos(b.tail).dot(front)) b.tail = t;
  }
  if (biped) {  // the hands: the terminals that are neither the head nor feet
    std::vector<int> hands;
    for (int t : others)
      if (t != b.head) hands.push_back(t);
    const double smid = mid(hands, left);
    for (int t : hands) b.part[t] = pos(t).dot(left) > smid ? "left hand" : "right hand";
    b.tail = -1;
  }
  if (b.head >= 0) b.part[b.head] = "head";
  if (b.tail >= 0) b.part[b.tail] = "tail";
  return b;
}

std::string part_of(const Body& b, int v) {
  auto it = b.part.find(v);
  return it == b.part.end() ? "other" : it->second;
}

// "source 4 (left hand) -> target 125 (left hand), ..." for failure messages.
std::string described_pairs(const SkeletonMatch& m, const Body& S, const Body& T) {
  std::string out;
  for (const auto& p : m.pairs)
    if (p.kind == "terminal")
      out += std::to_string(p.source) + " (" + part_of(S, p.source) + ") -> " +
             std::to_string(p.target) + " (" + part_of(T, p.target) + "); ";
  return out;
}

// Every source terminal of a kind in `kinds` that is matched goes to a target terminal of the
// same kind, and every kind present on both sides is matched at least once (fingers and toes of
// one hand or foot count as one).
void expect_parts_match(const SkeletonMatch& m, const Body& S, const Body& T,
                        const std::vector<std::string>& kinds, const std::string& what) {
  const std::string all = described_pairs(m, S, T);
  for (const std::string& kind : kinds) {
    bool in_source = false, in_target = false, matched = false;
    for (const auto& [v, k] : S.part) in_source |= k == kind;
    for (const auto& [v, k] : T.part) in_target |= k == kind;
    for (const auto& p : m.pairs) {
      if (p.kind != "terminal" || part_of(S, p.source) != kind) continue;
      EXPECT_EQ(part_of(T, p.target), kind)
          << what << ": the " << kind << " (source terminal " << p.source
          << ") was matched to target terminal " << p.target << ", a " << part_of(T, p.target)
          << ". Pairs: " << all;
      matched |= part_of(T, p.target) == kind;
    }
    if (in_source && in_target) {
      EXPECT_TRUE(matched) << what << ": no " << kind << " of the source was matched to the "
                           << kind << " of the target. Pairs: " << all;
    }
  }
}

}  // namespace

// Homer (an upright cartoon: huge head, short legs) against a man lying down (long legs, short
// head, fingers). The man's head once counted as a spur of an arm and his finger clusters made
// homer's head the best match of a finger.
TEST(SkelmatchExamples, HomerManHeadHandsFeet) {
  std::string why;
  const Skeleton* homer = example_skeleton("homer", &why);
  if (!homer) GTEST_SKIP() << why;
  const Skeleton* man = example_skeleton("man", &why);
  if (!man) GTEST_SKIP() << why;
  // homer.off stands along +y facing +z; man.off lies along +z (head at +z) facing -y.
  const Body S = classify(*homer, {0, 1, 0}, {0, 0, 1}, true);
  const Body T = classify(*man, {0, 0, 1}, {0, -1, 0}, true);
  Stopwatch w;
  const SkeletonMatch m = run_skelmatch(SkelmatchOptions(), *homer, *man, nullptr);
  const double ms = w.seconds() * 1000;
  std::cout << "[ homer -> man ] " << ms << " ms: " << described_pairs(m, S, T) << std::endl;
  const FeaturePair* head = find_pair(m, S.head);
  ASSERT_NE(head, nullptr) << "homer's head (terminal " << S.head
                           << ") is unmatched; the man's head is terminal " << T.head
                           << ". Pairs: " << described_pairs(m, S, T);
  EXPECT_EQ(head->target, T.head) << "homer's head (terminal " << S.head
                                  << ") was matched to man terminal " << head->target << " (a "
                                  << part_of(T, head->target) << "), not to the man's head ("
                                  << T.head << ")";
  expect_parts_match(m, S, T, {"left hand", "right hand", "left foot", "right foot"},
                     "homer -> man");
  EXPECT_LT(ms, 100) << "homer -> man took " << ms << " ms";
}

// Camel (hump, long neck and legs, two toes per foot, short tail) against a cow (long tail,
// horns and ears). The camel's tail and a hind leg used to swap with the cow's: intrinsically
// a camel's hind leg looks like the cow's tail; only the pairing of the legs tells them apart.
TEST(SkelmatchExamples, CamelCowHeadTailAndLegs) {
  std::string why;
  const Skeleton* camel = example_skeleton("camel", &why);
  if (!camel) GTEST_SKIP() << why;
  const Skeleton* cow = example_skeleton("cow", &why);
  if (!cow) GTEST_SKIP() << why;
  // camel.off: up +y, facing +z; cow.off: up +y, facing +x.
  const Body S = classify(*camel, {0, 1, 0}, {0, 0, 1}, false);
  const Body T = classify(*cow, {0, 1, 0}, {1, 0, 0}, false);
  Stopwatch w;
  const SkeletonMatch m = run_skelmatch(SkelmatchOptions(), *camel, *cow, nullptr);
  const double ms = w.seconds() * 1000;
  std::cout << "[ camel -> cow ] " << ms << " ms: " << described_pairs(m, S, T) << std::endl;
  for (const std::string kind : {"head", "tail"}) {
    const int s = kind == "head" ? S.head : S.tail, t = kind == "head" ? T.head : T.tail;
    const FeaturePair* p = find_pair(m, s);
    ASSERT_NE(p, nullptr) << "the camel's " << kind << " (terminal " << s
                          << ") is unmatched; the cow's is " << t
                          << ". Pairs: " << described_pairs(m, S, T);
    EXPECT_EQ(p->target, t) << "the camel's " << kind << " (terminal " << s
                            << ") was matched to cow terminal " << p->target << " (a "
                            << part_of(T, p->target) << "), not to the cow's " << kind << " (" << t
                            << ")";
  }
  expect_parts_match(m, S, T,
                     {"front-left foot", "front-right foot", "back-left foot", "back-right foot"},
                     "camel -> cow");
  EXPECT_LT(ms, 1000) << "camel -> cow took " << ms << " ms";
}

// Cow against a charging bull with long horns and no snout terminal: the cow's snout looks
// like a bull horn on its own, but the bull's horns are a symmetric pair and so are the cow's.
TEST(SkelmatchExamples, CowBullSnoutIsNoHorn) {
  std::string why;
  const Skeleton* cow = example_skeleton("cow", &why);
  if (!cow) GTEST_SKIP() << why;
  const Skeleton* bull = example_skeleton("bull", &why);
  if (!bull) GTEST_SKIP() << why;
  // cow.off: up +y, facing +x; bull.off: up +y, facing -x (its foremost terminal is a horn).
  const Body S = classify(*cow, {0, 1, 0}, {1, 0, 0}, false);
  const Body T = classify(*bull, {0, 1, 0}, {-1, 0, 0}, false);
  const SkeletonMatch m = run_skelmatch(SkelmatchOptions(), *cow, *bull, nullptr);
  std::cout << "[ cow -> bull ] " << described_pairs(m, S, T) << std::endl;
  const FeaturePair* snout = find_pair(m, S.head);
  EXPECT_EQ(snout, nullptr) << "the cow's snout (terminal " << S.head
                            << ") was matched to bull terminal " << (snout ? snout->target : -1)
                            << "; the bull has no snout terminal, only horns. Pairs: "
                            << described_pairs(m, S, T);
  const FeaturePair* tail = find_pair(m, S.tail);
  ASSERT_NE(tail, nullptr) << "the cow's tail (terminal " << S.tail << ") is unmatched";
  EXPECT_EQ(tail->target, T.tail) << "the cow's tail (terminal " << S.tail
                                  << ") was matched to bull terminal " << tail->target
                                  << ", not to the bull's tail (" << T.tail << ")";
  expect_parts_match(m, S, T,
                     {"front-left foot", "front-right foot", "back-left foot", "back-right foot"},
                     "cow -> bull");
}

// ---- degenerate skeletons -------------------------------------------------------------------

TEST(Skelmatch, DegenerateSkeletons) {
  Quadruped Q = make_quadruped();
  // A single node.
  Builder one;
  one.add({0, 0, 0}, 0.1);
  Skeleton single = one.finish();
  // A path (two terminals, no junction).
  Builder pb;
  int p0 = pb.add({0, 0, 0}, 0.1);
  int p1 = pb.chain(p0, {1, 0, 0}, 10, 0.1);
  Skeleton path = pb.finish();
  // A pure cycle (no features).
  Builder cb;
  int c0 = cb.add({1, 0, 0}, 0.1), prev = c0;
  for (int k = 1; k < 12; ++k) {
    int v = cb.add({std::cos(k * M_PI / 6), std::sin(k * M_PI / 6), 0}, 0.1);
    cb.s.edges.push_back({prev, v});
    prev = v;
  }
  cb.s.edges.push_back({prev, c0});
  Skeleton cycle = cb.finish();
  // The quadruped with a loop between its legs (a skeleton with a cycle).
  Builder lb;
  lb.s = Q.s;
  lb.s.edges.push_back({Q.lf, Q.rf});
  lb.s.terminals.clear();
  Skeleton looped = lb.finish();
  const std::vector<std::pair<std::string, const Skeleton*>> all = {{"single", &single},
                                                                    {"path", &path},
                                                                    {"cycle", &cycle},
                                                                    {"looped", &looped},
                                                                    {"quadruped", &Q.s}};
  for (const auto& [na, a] : all)
    for (const auto& [nb, b] : all) {
      SCOPED_TRACE(na + " -> " + nb);
      SkeletonMatch m;
      ASSERT_NO_THROW(m = run_skelmatch(SkelmatchOptions(), *a, *b, nullptr));
      ASSERT_EQ(m.source_to_target.size(), a->nodes.size());
      ASSERT_EQ(m.target_to_source.size(), b->nodes.size());
      for (const auto& x : m.source_to_target) {
        ASSERT_GE(x.branch, 0);
        ASSERT_LT(x.branch, static_cast<int>(b->branches.size()));
        ASSERT_TRUE(x.point.allFinite());
      }
      // The document round-trips.
      ASSERT_NO_THROW(skeleton_match_from_json(skeleton_match_to_json(m), "m.json", *a, *b));
    }
  // A path against itself: both ends matched, in order (the arc-length map is the identity).
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), path, path, nullptr);
  EXPECT_EQ(m.pairs.size(), 2u) << pairs_str(m);
  for (size_t v = 0; v < path.nodes.size(); ++v) {
    const Eigen::Vector3d& q = m.source_to_target[v].point;
    const Eigen::Vector3d& pv = path.nodes[v].position;
    EXPECT_TRUE((q - pv).norm() < 1e-9 || (q - (path.nodes[static_cast<size_t>(p0)].position +
                                                path.nodes[static_cast<size_t>(p1)].position - pv))
                                                  .norm() < 1e-9)
        << "node " << v;
  }
  // A disconnected skeleton is refused with the file name.
  Builder db;
  db.add({0, 0, 0}, 0.1);
  db.add({1, 0, 0}, 0.1);
  Skeleton two = db.finish();
  EXPECT_THROW(validate_skeleton_for_matching(two, "two.skel.json"), InvalidInputError);
}

TEST(Skelmatch, PinnedJunctionIsKept) {
  Quadruped Q = make_quadruped();
  std::vector<int> perm = random_perm(Q.s.nodes.size(), 23);
  auto id = [&](int v) { return perm[static_cast<size_t>(v)]; };
  Skeleton T = transform(Q.s, some_rotation(), 1.5, Eigen::Vector3d::Zero(), perm);
  json doc = {{"pairs", json::array({{{"source", Q.j2}, {"target", id(Q.j2)}}})}};
  ManualPairs manual = manual_pairs_from_json(doc, "pins.json");
  SkeletonMatch m = run_skelmatch(SkelmatchOptions(), Q.s, T, &manual);
  const FeaturePair* p = find_pair(m, Q.j2);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->origin, "manual");
  EXPECT_EQ(p->kind, "junction");
  const char* names[] = {"head", "lf", "rf", "lb", "rb", "j1", "j2", "tail"};
  std::vector<int> f = Q.features();
  for (size_t i = 0; i < f.size(); ++i) expect_pair(m, f[i], id(f[i]), names[i]);
  EXPECT_EQ(m.pairs.size(), f.size()) << pairs_str(m);
}
