#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "common/errors.h"
#include "common/json_io.h"
#include "common/log.h"
#include "common/mesh_io.h"
#include "common/part_mesh.h"
#include "common/parts.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "common/synthetic_shapes.h"
#include "stages/segment/face_graph.h"
#include "stages/segment/segment.h"
#include "stages/segment/skeleton_cuts.h"
#include "test_support.h"

using namespace xparam;

namespace {

// ---- Synthetic skeletons -------------------------------------------------------------------

// A skeleton given as chains of key points (indices into `keys`), each chain segment split into
// `subdivisions` edges. `vertex_chains[v]` lists the chains vertex v may be projected onto.
struct SkeletonSpec {
  std::vector<Eigen::Vector3d> keys;
  std::vector<std::vector<int>> chains;
  int subdivisions = 8;
};

Skeleton build_skeleton(const Mesh& mesh, const SkeletonSpec& spec,
                        const std::vector<std::vector<int>>& vertex_chains) {
  Skeleton s;
  std::map<int, int> key_node;
  auto node_of_key = [&](int k) {
    auto it = key_node.find(k);
    if (it != key_node.end()) return it->second;
    SkeletonNode n;
    n.id = static_cast<int>(s.nodes.size());
    n.position = spec.keys[static_cast<size_t>(k)];
    s.nodes.push_back(n);
    key_node[k] = n.id;
    return n.id;
  };
  // Per chain: its edges (node pairs).
  std::vector<std::vector<std::array<int, 2>>> chain_edges(spec.chains.size());
  for (size_t c = 0; c < spec.chains.size(); ++c) {
    const auto& ch = spec.chains[c];
    int prev = node_of_key(ch[0]);
    for (size_t i = 1; i < ch.size(); ++i) {
      const Eigen::Vector3d a = spec.keys[static_cast<size_t>(ch[i - 1])];
      const Eigen::Vector3d b = spec.keys[static_cast<size_t>(ch[i])];
      for (int k = 1; k <= spec.subdivisions; ++k) {
        int cur;
        if (k == spec.subdivisions) {
          cur = node_of_key(ch[i]);
        } else {
          SkeletonNode n;
          n.id = static_cast<int>(s.nodes.size());
          n.position = a + (b - a) * (static_cast<double>(k) / spec.subdivisions);
          s.nodes.push_back(n);
          cur = n.id;
        }
        s.edges.push_back({std::min(prev, cur), std::max(prev, cur)});
        chain_edges[c].push_back({prev, cur});
        prev = cur;
      }
    }
  }
  rebuild_skeleton_topology(s);
  // Edge -> (branch, index i of its first node in branch order, forward).
  std::map<std::pair<int, int>, std::pair<int, int>> edge_at;
  for (const auto& b : s.branches)
    for (size_t i = 0; i + 1 < b.nodes.size(); ++i) {
      edge_at[{b.nodes[i], b.nodes[i + 1]}] = {b.id, static_cast<int>(i)};
    }
  const int nv = mesh.num_vertices();
  s.mesh_vertices = nv;
  s.mesh_faces = mesh.num_faces();
  s.vertex_node.resize(static_cast<size_t>(nv));
  s.vertex_branch.resize(static_cast<size_t>(nv));
  s.vertex_coord.resize(static_cast<size_t>(nv));
  std::vector<double> rsum(s.nodes.size(), 0.0);
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d p = mesh.V.row(v).transpose();
    double best = 1e300;
    int bb = -1;
    double bt = 0;
    int bn = -1;
    Eigen::Vector3d bp = Eigen::Vector3d::Zero();
    for (int c : vertex_chains[static_cast<size_t>(v)])
      for (const auto& e : chain_edges[static_cast<size_t>(c)]) {
        const Eigen::Vector3d a = s.nodes[static_cast<size_t>(e[0])].position;
        const Eigen::Vector3d b = s.nodes[static_cast<size_t>(e[1])].position;
        const double u = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
        const Eigen::Vector3d q = a + u * (b - a);
        const double d = (p - q).squaredNorm();
        if (d < best) {
          best = d;
          bp = q;
          bn = u < 0.5 ? e[0] : e[1];
          auto it = edge_at.find({e[0], e[1]});
          double uu = u;
          if (it == edge_at.end()) {
            it = edge_at.find({e[1], e[0]});
            uu = 1 - u;
          }
          const auto& br = s.branches[static_cast<size_t>(it->second.first)];
          const int i = it->second.second;
          bb = br.id;
          bt = br.arc[static_cast<size_t>(i)] +
               uu * (br.arc[static_cast<size_t>(i) + 1] - br.arc[static_cast<size_t>(i)]);
        }
      }
    s.vertex_node[static_cast<size_t>(v)] = bn;
    s.vertex_branch[static_cast<size_t>(v)] = bb;
    s.vertex_coord[static_cast<size_t>(v)] = {bb, bt, bp};
    s.nodes[static_cast<size_t>(bn)].vertices.push_back(v);
    rsum[static_cast<size_t>(bn)] += (p - s.nodes[static_cast<size_t>(bn)].position).norm();
  }
  for (size_t n = 0; n < s.nodes.size(); ++n)
    if (!s.nodes[n].vertices.empty()) s.nodes[n].radius = rsum[n] / s.nodes[n].vertices.size();
  return s;
}

// The quadruped's skeleton: spine tail tip - tail root - hind junction - front junction - neck
// root - head joint - head tip, and each leg junction - hip - foot.
SkeletonSpec quadruped_spec(const SyntheticShape& q) {
  // bones: 0 body, 1 neck, 2 head, 3 tail, 4..7 legs (front_left, front_right, hind_left,
  // hind_right).
  SkeletonSpec spec;
  const auto& b = q.bones;
  const Eigen::Vector3d hind(b[6].a.x(), 0, 0), front(b[4].a.x(), 0, 0);
  spec.keys = {b[3].b, b[3].a, hind,   front,  b[1].a, b[1].b, b[2].b, b[4].a,
               b[4].b, b[5].a, b[5].b, b[6].a, b[6].b, b[7].a, b[7].b};
  // Rotated / scaled copies: hind and front junctions follow the body axis through b[0].
  const Eigen::Vector3d axis0 = b[0].a, axis1 = b[0].b;
  auto on_axis = [&](const Eigen::Vector3d& hip) {
    const Eigen::Vector3d d = (axis1 - axis0).normalized();
    return Eigen::Vector3d(axis0 + (hip - axis0).dot(d) * d);
  };
  spec.keys[2] = on_axis(b[6].a);
  spec.keys[3] = on_axis(b[4].a);
  (void)hind;
  (void)front;
  spec.chains = {{0, 1, 2}, {2, 3}, {3, 4, 5, 6}, {3, 7, 8}, {3, 9, 10}, {2, 11, 12}, {2, 13, 14}};
  return spec;
}

// Chains a quadruped vertex may project onto, from its limb.
std::vector<std::vector<int>> quadruped_vertex_chains(const SyntheticShape& q) {
  std::vector<std::vector<int>> out(q.vertex_limb.size());
  for (size_t v = 0; v < q.vertex_limb.size(); ++v) {
    switch (q.vertex_limb[v]) {
      case -1:
        out[v] = {0, 1, 2};
        break;  // body: the spine (tail chain's body end included)
      case 0:
        out[v] = {2};
        break;
      case 1:
        out[v] = {0};
        break;
      default:
        out[v] = {q.vertex_limb[v] + 1};
        break;  // legs: chains 3..6
    }
  }
  return out;
}

Skeleton quadruped_skeleton(const SyntheticShape& q) {
  return build_skeleton(q.mesh, quadruped_spec(q), quadruped_vertex_chains(q));
}

// The identity correspondence between two skeletons built from the same spec.
SkeletonMatch identity_match(const Skeleton& a, const Skeleton& b) {
  SkeletonMatch m;
  for (int v : a.terminals) m.pairs.push_back({v, v, 1.0, "auto", "terminal"});
  for (int v : a.junctions) m.pairs.push_back({v, v, 1.0, "auto", "junction"});
  std::sort(m.pairs.begin(), m.pairs.end(),
            [](const FeaturePair& x, const FeaturePair& y) { return x.source < y.source; });
  auto place = [](const Skeleton& s, int node) {
    for (const auto& br : s.branches)
      for (size_t i = 0; i < br.nodes.size(); ++i)
        if (br.nodes[i] == node)
          return SkeletonPoint{br.id, br.arc[i], s.nodes[static_cast<size_t>(node)].position};
    return SkeletonPoint{};
  };
  for (size_t n = 0; n < a.nodes.size(); ++n)
    m.source_to_target.push_back(place(b, static_cast<int>(n)));
  for (size_t n = 0; n < b.nodes.size(); ++n)
    m.target_to_source.push_back(place(a, static_cast<int>(n)));
  return m;
}

// A torus around +Z: major radius R, minor radius r, nu x nv vertices, outward oriented.
Mesh torus(double R, double r, int nu, int nv) {
  Mesh m;
  m.V.resize(nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      m.V.row(i * nv + j) << (R + r * std::cos(v)) * std::cos(u),
          (R + r * std::cos(v)) * std::sin(u), r * std::sin(v);
    }
  m.F.resize(2 * nu * nv, 3);
  int f = 0;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const int a = i * nv + j, b = ((i + 1) % nu) * nv + j, c = ((i + 1) % nu) * nv + (j + 1) % nv,
                d = i * nv + (j + 1) % nv;
      m.F.row(f++) << a, b, c;
      m.F.row(f++) << a, c, d;
    }
  if (signed_volume(m) < 0) m.F.col(1).swap(m.F.col(2));
  return m;
}

// ---- Fixtures -------------------------------------------------------------------------------

const SyntheticShape& quadruped() {
  static const SyntheticShape q = make_quadruped(QuadrupedOptions());
  return q;
}

struct Pair {
  Mesh source, target;
  Skeleton ss, ts;
  SkeletonMatch match;
};

Pair quadruped_with(const SyntheticShape& target_shape) {
  Pair p;
  p.source = quadruped().mesh;
  p.target = target_shape.mesh;
  p.ss = quadruped_skeleton(quadruped());
  p.ts = quadruped_skeleton(target_shape);
  p.match = identity_match(p.ss, p.ts);
  return p;
}

ShapeTransform rigid(std::uint64_t seed, bool permute = false) {
  ShapeTransform t;
  t.rotation = random_rotation(seed);
  t.translation = Eigen::Vector3d(0.3, -1.2, 2.0);
  t.scale = 1.7;
  t.permute = permute;
  t.seed = seed;
  return t;
}

// ---- Checks ---------------------------------------------------------------------------------

std::vector<char> face_set(const std::vector<int>& faces, int nf) {
  std::vector<char> in(static_cast<size_t>(nf), 0);
  for (int f : faces) in[static_cast<size_t>(f)] = 1;
  return in;
}

// Topology of every part on both sides, coverage, overlap on every cut, matching points on the
// open loops. `what` names the case in messages.
void expect_valid_segmentation(const Segmentation& seg, const Mesh& source, const Mesh& target,
                               const std::string& what) {
  ASSERT_FALSE(seg.parts.empty()) << what << ": no parts";
  const FaceGraph gs = build_face_graph(source), gt = build_face_graph(target);
  for (int side = 0; side < 2; ++side) {
    const Mesh& m = side == 0 ? source : target;
    const FaceGraph& g = side == 0 ? gs : gt;
    const std::string sname = what + " (" + (side == 0 ? "source" : "target") + ")";
    std::vector<int> cover(static_cast<size_t>(m.num_faces()), 0);
    for (const Part& p : seg.parts) {
      const PartSide& s = side == 0 ? p.source : p.target;
      const std::string where = sname + " part " + std::to_string(p.id);
      for (int f : s.faces) ++cover[static_cast<size_t>(f)];
      const auto in = face_set(s.faces, m.num_faces());
      const FaceSetTopology t = face_set_topology(m, g, in);
      EXPECT_EQ(t.components, 1) << where << ": components";
      EXPECT_EQ(t.genus, 0) << where << ": genus";
      EXPECT_EQ(t.nonmanifold_vertices, 0) << where << ": vertices where the part touches itself";
      EXPECT_EQ(t.boundaries, static_cast<int>(s.boundaries.size())) << where << ": loop count";
      EXPECT_EQ(t.euler + t.boundaries - 1, 1)
          << where << ": Euler characteristic after filling all but one loop";
      int open = 0;
      for (const auto& b : s.boundaries) open += b.open ? 1 : 0;
      EXPECT_EQ(open, 1) << where << ": open loops";
      // Core faces are a subset of the faces.
      for (int f : s.core_faces)
        EXPECT_TRUE(in[static_cast<size_t>(f)]) << where << ": core face " << f << " not in faces";
      // The embed stage's own check.
      try {
        PartMesh pm = build_part_mesh(m, s, "parts.json", where);
        EXPECT_EQ(pm.num_real_faces, static_cast<int>(s.faces.size())) << where;
      } catch (const std::exception& e) {
        ADD_FAILURE() << where << ": build_part_mesh refused it: " << e.what();
      }
      // Matching points on the open loop.
      std::set<int> open_loop;
      for (const auto& b : s.boundaries)
        if (b.open) open_loop.insert(b.vertices.begin(), b.vertices.end());
      EXPECT_GE(p.matching_points.size(), 1u) << where << ": matching points";
      for (const auto& mp : p.matching_points) {
        const int v = side == 0 ? mp.source_vertex : mp.target_vertex;
        EXPECT_TRUE(open_loop.count(v))
            << where << ": matching point " << v << " not on the open loop";
      }
    }
    int uncovered = 0;
    for (int c : cover) uncovered += c == 0 ? 1 : 0;
    EXPECT_EQ(uncovered, 0) << sname << ": faces in no part";
    // Overlap on every cut.
    for (const auto& c : seg.cuts) {
      const PartSide& a = side == 0 ? seg.parts[static_cast<size_t>(c.parts[0])].source
                                    : seg.parts[static_cast<size_t>(c.parts[0])].target;
      const PartSide& b = side == 0 ? seg.parts[static_cast<size_t>(c.parts[1])].source
                                    : seg.parts[static_cast<size_t>(c.parts[1])].target;
      std::vector<int> both;
      std::set_intersection(a.faces.begin(), a.faces.end(), b.faces.begin(), b.faces.end(),
                            std::back_inserter(both));
      EXPECT_GT(both.size(), 0u) << sname << ": no overlap on cut " << c.id;
      // The band reaches both ways past the seam: some faces of a's core are in b and vice versa.
      const auto bin = face_set(b.faces, m.num_faces()), ain = face_set(a.faces, m.num_faces());
      int a_in_b = 0, b_in_a = 0;
      for (int f : a.core_faces) a_in_b += bin[static_cast<size_t>(f)];
      for (int f : b.core_faces) b_in_a += ain[static_cast<size_t>(f)];
      EXPECT_GT(a_in_b, 0) << sname << ": part " << c.parts[1] << " does not grow across cut "
                           << c.id;
      EXPECT_GT(b_in_a, 0) << sname << ": part " << c.parts[0] << " does not grow across cut "
                           << c.id;
    }
  }
}

}  // namespace

// ---- Tests ------------------------------------------------------------------------------------

TEST(SegmentSkeleton, FilterRemovesSmallSpurKeepsLimbs) {
  const SyntheticShape& q = quadruped();
  SkeletonSpec spec = quadruped_spec(q);
  // A small spur ("ear") on the head: 0.06 long, from the head joint upward.
  spec.keys.push_back(spec.keys[5] + Eigen::Vector3d(0, 0.06, 0));
  spec.chains.push_back({5, static_cast<int>(spec.keys.size()) - 1});
  auto vc = quadruped_vertex_chains(q);
  const Skeleton s = build_skeleton(q.mesh, spec, vc);
  EXPECT_EQ(s.terminals.size(), 7u) << "the spur adds a terminal";
  const FilteredSkeleton f = filter_skeleton(s, 0.1, 0.01, nullptr);
  ASSERT_EQ(f.removed_tips.size(), 1u) << "exactly the spur is filtered";
  EXPECT_EQ(s.nodes[static_cast<size_t>(f.removed_tips[0])].position.y(), spec.keys.back().y())
      << "the filtered tip is the spur's";
  // 6 terminal paths + the path between the two leg junctions.
  EXPECT_EQ(f.paths.size(), 7u) << "main paths after filtering";
  int terminal = 0;
  for (const auto& p : f.paths) terminal += p.terminal ? 1 : 0;
  EXPECT_EQ(terminal, 6) << "terminal main paths";
}

TEST(SegmentSkeleton, FilterNeverGoesBelowTwoTerminals) {
  const SyntheticShape& q = quadruped();
  const Skeleton s = quadruped_skeleton(q);
  const FilteredSkeleton f = filter_skeleton(s, 0.99, 0.9, nullptr);
  int tips = 0;
  for (int d : f.degree) tips += d == 1 ? 1 : 0;
  EXPECT_EQ(tips, 2) << "filtering everything leaves one path";
  EXPECT_EQ(f.paths.size(), 1u) << "one main path remains";
}

TEST(SegmentSkeleton, SplitAtCutsGivesPiecesPerFeature) {
  const Skeleton s = quadruped_skeleton(quadruped());
  const FilteredSkeleton f = filter_skeleton(s, 0.1, 0.01, nullptr);
  std::vector<CutPoint> cuts;
  for (const auto& p : f.paths) cuts.push_back(cut_on_path(s, p, 0.5 * p.length));
  const SkeletonPieces pieces = split_skeleton(s, cuts);
  EXPECT_EQ(pieces.count, 8) << "7 cuts on a tree give 8 pieces";
  std::set<int> feature_pieces;
  for (int v : s.terminals) feature_pieces.insert(pieces.node_piece[static_cast<size_t>(v)]);
  for (int v : s.junctions) feature_pieces.insert(pieces.node_piece[static_cast<size_t>(v)]);
  EXPECT_EQ(feature_pieces.size(), 8u) << "every feature node in its own piece";
  for (size_t c = 0; c < cuts.size(); ++c)
    EXPECT_NE(pieces.cut_sides[c][0], pieces.cut_sides[c][1]) << "cut " << c << " separates";
}

namespace {
// A path of two branches 0 -> hub -> tip along X, the hub at x = hub_x carrying a filtered spur.
struct HubPath {
  Skeleton s;
  SkeletonPath path;
  std::vector<int> degree;
};
HubPath hub_path(double hub_x, double length, double hub_radius, double start_radius) {
  HubPath h;
  const double xs[] = {0, hub_x, length};
  for (int i = 0; i < 4; ++i) {
    SkeletonNode n;
    n.id = i;
    n.position = i < 3 ? Eigen::Vector3d(xs[i], 0, 0) : Eigen::Vector3d(hub_x, 0.3, 0);
    n.radius = i == 0 ? start_radius : (i == 1 ? hub_radius : 0.2);
    h.s.nodes.push_back(n);
  }
  auto branch = [&](int a, int b) {
    SkeletonBranch br;
    br.id = static_cast<int>(h.s.branches.size());
    br.nodes = {a, b};
    br.length =
        (h.s.nodes[static_cast<size_t>(b)].position - h.s.nodes[static_cast<size_t>(a)].position)
            .norm();
    br.arc = {0, br.length};
    h.s.branches.push_back(br);
  };
  branch(0, 1);
  branch(1, 2);
  branch(1, 3);  // the filtered spur
  h.degree = {3, 3, 1, 1};
  h.path.branches = {0, 1};
  h.path.reversed = {0, 0};
  h.path.offset = {0, hub_x};
  h.path.start = 0;
  h.path.end = 2;
  h.path.length = length;
  h.path.terminal = true;
  return h;
}
}  // namespace

TEST(SegmentSkeleton, CutsMoveOffHubsWhereFilteredBranchesHang) {
  const HubPath h = hub_path(5, 10, 1, 1);
  // On the hub, or within one radius of it: moved to the window's inner edge.
  EXPECT_DOUBLE_EQ(move_cut_off_hubs(h.s, h.path, h.degree, 5.0, true, 1.0), 4.0)
      << "a cut on the hub must move toward the inner end";
  EXPECT_DOUBLE_EQ(move_cut_off_hubs(h.s, h.path, h.degree, 5.5, true, 1.0), 4.0)
      << "a cut just past the hub must move back before it";
  EXPECT_DOUBLE_EQ(move_cut_off_hubs(h.s, h.path, h.degree, 5.0, false, 1.0), 6.0)
      << "with the inner end at the path's end the cut moves the other way";
  EXPECT_DOUBLE_EQ(move_cut_off_hubs(h.s, h.path, h.degree, 7.0, true, 1.0), 7.0)
      << "a cut clear of the hub must not move";
  EXPECT_DOUBLE_EQ(move_cut_off_hubs(h.s, h.path, h.degree, 5.0, true, 0.0), 5.0)
      << "clearance 0 disables the rule";
  EXPECT_DOUBLE_EQ(move_cut_off_hubs(h.s, h.path, h.degree, 5.0, true, 2.0), 3.0)
      << "the window scales with the clearance";
  // A hub near the inner end: moving inward would come within one radius of the path's start,
  // so the cut moves outward past the hub instead.
  const HubPath near = hub_path(1.5, 10, 1, 1);
  EXPECT_DOUBLE_EQ(move_cut_off_hubs(near.s, near.path, near.degree, 1.5, true, 1.0), 2.5)
      << "a hub next to the inner end must send the cut outward";
  // A hub whose window covers the whole path: nowhere to go, the cut stays.
  const HubPath wide = hub_path(5, 10, 6, 1);
  EXPECT_DOUBLE_EQ(move_cut_off_hubs(wide.s, wide.path, wide.degree, 5.0, true, 1.0), 5.0)
      << "with no admissible position the cut must stay";
}

TEST(Segment, QuadrupedAndRigidCopy) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(7));
  const Pair p = quadruped_with(moved.shape);
  Stopwatch clock;
  const Segmentation seg =
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, nullptr);
  log_info("quadruped (" + std::to_string(p.source.num_vertices()) + " vertices) segmented in " +
           std::to_string(clock.seconds()) + " s");
  EXPECT_EQ(seg.parts.size(), 8u) << "6 limbs + 2 hubs";
  EXPECT_EQ(seg.cuts.size(), 7u) << "one cut per main path";
  expect_valid_segmentation(seg, p.source, p.target, "quadruped/rigid copy");
  for (const Part& part : seg.parts) {
    EXPECT_EQ(part.source.faces, part.target.faces)
        << "part " << part.id << ": the rigid copy must get the same faces";
    EXPECT_EQ(part.source.core_faces, part.target.core_faces)
        << "part " << part.id << ": core faces";
    ASSERT_FALSE(part.matching_points.empty()) << "part " << part.id;
    for (const auto& mp : part.matching_points) {
      EXPECT_EQ(mp.source_vertex, mp.target_vertex)
          << "part " << part.id << ": automatic matching point differs on the rotated copy";
      EXPECT_EQ(mp.origin, "auto") << "part " << part.id;
    }
  }
}

TEST(Segment, MatchingPointsFollowAPermutedRotatedCopy) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(11, true));
  const Pair p = quadruped_with(moved.shape);
  SegmentOptions o;
  o.matching_points = 2;
  const Segmentation seg = run_segment(o, p.source, p.target, p.ss, p.ts, p.match, nullptr);
  EXPECT_EQ(seg.parts.size(), 8u) << "parts";
  expect_valid_segmentation(seg, p.source, p.target, "quadruped/permuted copy");
  for (const Part& part : seg.parts) {
    EXPECT_EQ(part.matching_points.size(), 2u) << "part " << part.id << ": two points requested";
    for (const auto& mp : part.matching_points)
      EXPECT_EQ(moved.vertex_from[static_cast<size_t>(mp.target_vertex)], mp.source_vertex)
          << "part " << part.id << ": the matching point must be the same surface vertex";
    // Faces correspond through the permutation.
    std::vector<int> back;
    for (int f : part.target.faces) back.push_back(moved.face_from[static_cast<size_t>(f)]);
    std::sort(back.begin(), back.end());
    EXPECT_EQ(back, part.source.faces) << "part " << part.id << ": faces under the permutation";
  }
}

TEST(Segment, PosedQuadrupedPartsAreTheSameRegions) {
  QuadrupedPose pose;
  pose.leg_swing = {0.5, -0.3, -0.4, 0.35};
  pose.neck_angle = 1.0;
  pose.tail_angle = -0.1;
  const SyntheticShape posed = pose_quadruped(quadruped(), QuadrupedOptions(), pose);
  const Pair p = quadruped_with(posed);
  const Segmentation seg =
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, nullptr);
  EXPECT_EQ(seg.parts.size(), 8u) << "parts";
  expect_valid_segmentation(seg, p.source, p.target, "quadruped/posed");
  // Same connectivity: vertex i <-> vertex i, face f <-> face f.
  for (const Part& part : seg.parts) {
    std::vector<int> both;
    std::set_intersection(part.source.core_faces.begin(), part.source.core_faces.end(),
                          part.target.core_faces.begin(), part.target.core_faces.end(),
                          std::back_inserter(both));
    const double agree =
        static_cast<double>(both.size()) /
        std::max<size_t>(1, std::max(part.source.core_faces.size(), part.target.core_faces.size()));
    EXPECT_GT(agree, 0.85) << "part " << part.id << ": core faces agree only " << agree;
    // Matching points near each other on the rest shape.
    for (const auto& mp : part.matching_points) {
      const Eigen::Vector3d a = p.source.V.row(mp.source_vertex).transpose();
      const Eigen::Vector3d b = p.source.V.row(mp.target_vertex).transpose();
      EXPECT_LT((a - b).norm(), 0.15)
          << "part " << part.id << ": matching points " << mp.source_vertex << " and "
          << mp.target_vertex << " are far apart on the rest shape";
    }
  }
}

TEST(Segment, CapsuleGivesTwoDisks) {
  const SyntheticShape c = make_capsule();
  SkeletonSpec spec;
  spec.keys = {c.tips[0], Eigen::Vector3d::Zero(), c.tips[1]};
  spec.chains = {{0, 1, 2}};
  const Skeleton s =
      build_skeleton(c.mesh, spec, std::vector<std::vector<int>>(c.mesh.V.rows(), {0}));
  const TransformedShape moved = transform_shape(c, rigid(3));
  const Skeleton t = build_skeleton(
      moved.shape.mesh,
      SkeletonSpec{
          {moved.shape.tips[0],
           rigid(3).scale * rigid(3).rotation * Eigen::Vector3d::Zero() + rigid(3).translation,
           moved.shape.tips[1]},
          {{0, 1, 2}},
          8},
      std::vector<std::vector<int>>(c.mesh.V.rows(), {0}));
  const Segmentation seg =
      run_segment(SegmentOptions(), c.mesh, moved.shape.mesh, s, t, identity_match(s, t), nullptr);
  ASSERT_EQ(seg.parts.size(), 2u) << "a capsule is cut once";
  expect_valid_segmentation(seg, c.mesh, moved.shape.mesh, "capsule");
  for (const Part& part : seg.parts) {
    EXPECT_EQ(part.source.boundaries.size(), 1u) << "part " << part.id << ": one loop";
    for (const auto& mp : part.matching_points)
      EXPECT_EQ(mp.source_vertex, mp.target_vertex) << "part " << part.id;
  }
}

TEST(Segment, Deterministic) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(5));
  const Pair p = quadruped_with(moved.shape);
  const std::string a = format_json(segmentation_to_json(
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, nullptr)));
  const std::string b = format_json(segmentation_to_json(
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, nullptr)));
  EXPECT_EQ(a, b) << "two runs differ";
}

TEST(Segment, JsonRoundTrip) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(5));
  const Pair p = quadruped_with(moved.shape);
  const Segmentation seg =
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, nullptr);
  const json doc = segmentation_to_json(seg);
  const Segmentation back = segmentation_from_json(doc, "parts.json");
  EXPECT_EQ(format_json(segmentation_to_json(back)), format_json(doc))
      << "round trip changes the document";
}

TEST(Segment, CutPositionMovesTheCut) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(5));
  const Pair p = quadruped_with(moved.shape);
  SegmentOptions o;
  const Segmentation mid = run_segment(o, p.source, p.target, p.ss, p.ts, p.match, nullptr);
  o.cut_position = 0.3;
  const Segmentation near = run_segment(o, p.source, p.target, p.ss, p.ts, p.match, nullptr);
  ASSERT_EQ(mid.parts.size(), near.parts.size()) << "parts";
  // Limb tips (parts with one cut) get larger when the cut moves toward the body.
  int grown = 0, leaves = 0;
  for (size_t k = 0; k < mid.parts.size(); ++k) {
    if (mid.parts[k].source.boundaries.size() != 1) continue;
    ++leaves;
    grown += near.parts[k].source.core_faces.size() > mid.parts[k].source.core_faces.size() ? 1 : 0;
  }
  EXPECT_EQ(grown, leaves) << "every limb tip part grows when cut_position = 0.3";
}

TEST(Segment, UserMatchingPointsOverride) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(5));
  const Pair p = quadruped_with(moved.shape);
  const Segmentation seg =
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, nullptr);
  const Part& part = seg.parts[2];
  const PartBoundary* open = nullptr;
  for (const auto& b : part.source.boundaries)
    if (b.open) open = &b;
  ASSERT_NE(open, nullptr) << "open loop";
  const int sv = open->vertices[open->vertices.size() / 2];
  // Target given as a point near the same vertex (on the copy), source as a vertex id.
  const Eigen::Vector3d tp = moved.shape.mesh.V.row(sv).transpose();
  const json doc = {
      {"points",
       {{{"part", 2}, {"source_vertex", sv}, {"target_point", {tp.x(), tp.y(), tp.z()}}}}}};
  const UserMatchingPoints user = user_matching_points_from_json(doc, "mp.json");
  const Segmentation with =
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, &user);
  ASSERT_EQ(with.parts[2].matching_points.size(), 1u) << "user points replace the automatic ones";
  EXPECT_EQ(with.parts[2].matching_points[0].origin, "user") << "origin";
  EXPECT_EQ(with.parts[2].matching_points[0].source_vertex, sv) << "source vertex kept";
  EXPECT_EQ(with.parts[2].matching_points[0].target_vertex, sv) << "target point snapped";
  EXPECT_EQ(with.parts[3].matching_points[0].origin, "auto") << "other parts keep automatic points";

  const json bad_part = {{"points", {{{"part", 99}, {"source_vertex", 0}, {"target_vertex", 0}}}}};
  const UserMatchingPoints u2 = user_matching_points_from_json(bad_part, "mp.json");
  EXPECT_THROW(run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, &u2),
               InvalidInputError)
      << "part out of range";
}

TEST(Segment, UserMatchingPointFileErrors) {
  EXPECT_THROW(user_matching_points_from_json(json::array(), "mp.json"), InvalidInputError)
      << "not an object";
  EXPECT_THROW(user_matching_points_from_json({{"points", {{{"source_vertex", 1}}}}}, "mp.json"),
               InvalidInputError)
      << "missing part";
  EXPECT_THROW(user_matching_points_from_json({{"points",
                                                {{{"part", 0},
                                                  {"source_vertex", 1},
                                                  {"source_point", {0, 0, 0}},
                                                  {"target_vertex", 2}}}}},
                                              "mp.json"),
               InvalidInputError)
      << "both vertex and point";
  EXPECT_THROW(
      user_matching_points_from_json(
          {{"points", {{{"part", 0}, {"source_vertex", 1}, {"target_point", {0, 0}}}}}}, "mp.json"),
      InvalidInputError)
      << "short point";
  try {
    user_matching_points_from_json({{"points", {{{"part", 0}}}}}, "mp.json");
    ADD_FAILURE() << "missing sides accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("mp.json"), std::string::npos) << "message names the file";
  }
}

TEST(Segment, InconsistentInputsAreRefused) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(5));
  Pair p = quadruped_with(moved.shape);
  Skeleton bad = p.ss;
  bad.vertex_coord.pop_back();
  EXPECT_THROW(run_segment(SegmentOptions(), p.source, p.target, bad, p.ts, p.match, nullptr),
               InvalidInputError)
      << "skeleton vertex count";
  SkeletonMatch m = p.match;
  m.source_to_target.pop_back();
  EXPECT_THROW(run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, m, nullptr),
               InvalidInputError)
      << "match node count";
}

TEST(SegmentCli, RunsAndChecksInputs) {
  const std::string bin = xparam::testing::stage_binary("segment");
  if (!std::ifstream(bin)) GTEST_SKIP() << "xparam-segment not built";
  const std::string dir = xparam::testing::temp_dir("segment-cli");
  const TransformedShape moved = transform_shape(quadruped(), rigid(5));
  const Pair p = quadruped_with(moved.shape);
  const std::string sm = dir + "/s.off", tm = dir + "/t.off";
  write_mesh(sm, p.source);
  write_mesh(tm, p.target);
  write_json_document(dir + "/s.skel.json", skeleton_to_json(p.ss));
  write_json_document(dir + "/t.skel.json", skeleton_to_json(p.ts));
  json match = skeleton_match_to_json(p.match);
  write_json_document(dir + "/match.json", match);
  const std::string common = bin + " --source-mesh " + sm + " --target-mesh " + tm +
                             " --source-skel " + dir + "/s.skel.json --target-skel " + dir +
                             "/t.skel.json --match " + dir + "/match.json";
  std::string out;
  ASSERT_EQ(xparam::testing::run_command(common + " --out " + dir + "/parts.json --source-ply " +
                                             dir + "/s.ply --target-ply " + dir + "/t.ply",
                                         &out),
            0)
      << out;
  const json doc = read_json_document(dir + "/parts.json", "parts", kPartsSchemaMajor);
  EXPECT_EQ(doc["parts"].size(), 8u) << "parts in the CLI output";
  EXPECT_EQ(provenance_input_hash(doc, "source_mesh").size(), 64u) << "source mesh hash recorded";
  EXPECT_TRUE(std::ifstream(dir + "/s.ply").good()) << "source PLY written";
  // A skeleton of another mesh: exit 3, naming the file.
  write_json_document(dir + "/wrong.skel.json", skeleton_to_json(p.ss));
  {
    Skeleton other = p.ss;
    other.mesh_vertices = 10;
    other.vertex_node.resize(10);
    other.vertex_branch.resize(10);
    other.vertex_coord.resize(10);
    write_json_document(dir + "/wrong.skel.json", skeleton_to_json(other));
  }
  const std::string wrong = bin + " --source-mesh " + sm + " --target-mesh " + tm +
                            " --source-skel " + dir + "/wrong.skel.json --target-skel " + dir +
                            "/t.skel.json --match " + dir + "/match.json --out " + dir + "/x.json";
  EXPECT_EQ(xparam::testing::run_command(wrong, &out), 3) << out;
  EXPECT_NE(out.find("wrong.skel.json"), std::string::npos) << "message names the file: " << out;
  // A match made from other skeletons: exit 3.
  match["provenance"] = {
      {"inputs", {{{"role", "source_skeleton"}, {"path", "x"}, {"sha256", std::string(64, '0')}}}}};
  write_json_document(dir + "/match2.json", match);
  EXPECT_EQ(xparam::testing::run_command(common.substr(0, common.find(" --match")) + " --match " +
                                             dir + "/match2.json --out " + dir + "/y.json",
                                         &out),
            3)
      << out;
  EXPECT_NE(out.find("match2.json"), std::string::npos) << "message names the match: " << out;
  // A user matching-point file with a bad part: exit 3.
  xparam::testing::write_text(
      dir, "mp.json", R"({"points": [{"part": 40, "source_vertex": 0, "target_vertex": 0}]})");
  EXPECT_EQ(xparam::testing::run_command(
                common + " --matching-points " + dir + "/mp.json --out " + dir + "/z.json", &out),
            3)
      << out;
}

TEST(Segment, TorusWithACycleSkeletonGivesTwoAnnuli) {
  const Mesh m = torus(1.0, 0.35, 64, 24);
  SkeletonSpec spec;
  const int n = 24;
  for (int k = 0; k < n; ++k)
    spec.keys.push_back(Eigen::Vector3d(std::cos(2 * M_PI * k / n), std::sin(2 * M_PI * k / n), 0));
  std::vector<int> chain;
  for (int k = 0; k < n; ++k) chain.push_back(k);
  chain.push_back(0);
  spec.chains = {chain};
  spec.subdivisions = 1;
  const std::vector<std::vector<int>> all(static_cast<size_t>(m.num_vertices()), {0});
  const Skeleton s = build_skeleton(m, spec, all);
  ASSERT_EQ(s.branches.size(), 1u) << "one cycle branch";
  ASSERT_TRUE(s.terminals.empty()) << "no terminals";
  Mesh moved = m;
  const Eigen::Matrix3d R = random_rotation(9);
  for (int i = 0; i < moved.num_vertices(); ++i)
    moved.V.row(i) = (R * m.V.row(i).transpose()).transpose();
  SkeletonSpec spec_t = spec;
  for (auto& k : spec_t.keys) k = R * k;
  const Skeleton t = build_skeleton(moved, spec_t, all);
  const Segmentation seg =
      run_segment(SegmentOptions(), m, moved, s, t, identity_match(s, t), nullptr);
  ASSERT_EQ(seg.parts.size(), 2u) << "a cycle is cut twice";
  expect_valid_segmentation(seg, m, moved, "torus");
  for (const Part& part : seg.parts) {
    EXPECT_EQ(part.source.boundaries.size(), 2u) << "part " << part.id << ": an annulus";
    for (const auto& mp : part.matching_points)
      EXPECT_EQ(mp.source_vertex, mp.target_vertex) << "part " << part.id << ": rotated copy";
  }
}

TEST(Segment, PartWithAHandleIsRefused) {
  // A straight skeleton through a torus cut near one end: the large part keeps the hole.
  const Mesh m = torus(1.0, 0.35, 64, 24);
  SkeletonSpec spec;
  spec.keys = {Eigen::Vector3d(-1.3, 0, 0), Eigen::Vector3d(1.3, 0, 0)};
  spec.chains = {{0, 1}};
  spec.subdivisions = 26;
  const std::vector<std::vector<int>> all(static_cast<size_t>(m.num_vertices()), {0});
  const Skeleton s = build_skeleton(m, spec, all);
  SegmentOptions o;
  o.cut_position = 0.15;
  try {
    run_segment(o, m, m, s, s, identity_match(s, s), nullptr);
    ADD_FAILURE() << "a part with a handle was accepted";
  } catch (const AlgorithmError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("genus 1"), std::string::npos) << "message names the genus: " << msg;
    EXPECT_NE(msg.find("part "), std::string::npos) << "message names the part: " << msg;
  }
}

TEST(Segment, UnmatchedLimbIsFiltered) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(5));
  Pair p = quadruped_with(moved.shape);
  // Forget the match of the front-left foot (limb 2).
  int foot = -1;
  double best = 1e300;
  for (int v : p.ss.terminals) {
    const double d = (p.ss.nodes[static_cast<size_t>(v)].position - quadruped().tips[2]).norm();
    if (d < best) {
      best = d;
      foot = v;
    }
  }
  p.match.pairs.erase(std::remove_if(p.match.pairs.begin(), p.match.pairs.end(),
                                     [&](const FeaturePair& f) { return f.source == foot; }),
                      p.match.pairs.end());
  SegmentReport report;
  const Segmentation seg =
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, nullptr, &report);
  EXPECT_EQ(seg.parts.size(), 7u) << "the unmatched leg stays in its hub";
  ASSERT_EQ(report.filtered_tips.size(), 1u) << "one terminal path filtered";
  EXPECT_EQ(report.filtered_tips[0], foot) << "the unmatched foot";
  expect_valid_segmentation(seg, p.source, p.target, "quadruped without one foot pair");
  // The unmatched leg's vertices are in the same part on both sides.
  const auto& limb = quadruped().vertex_limb;
  std::map<int, int> where_s, where_t;
  for (const Part& part : seg.parts) {
    for (int f : part.source.core_faces)
      if (limb[static_cast<size_t>(p.source.F(f, 0))] == 2) ++where_s[part.id];
    for (int f : part.target.core_faces)
      if (limb[static_cast<size_t>(p.target.F(f, 0))] == 2) ++where_t[part.id];
  }
  EXPECT_EQ(where_s, where_t) << "the leg's faces per part differ between the sides";
}

TEST(Segment, InconsistentCutTransferIsDropped) {
  const TransformedShape moved = transform_shape(quadruped(), rigid(5));
  Pair p = quadruped_with(moved.shape);
  // Map the front-left leg's nodes onto the front-right leg: both cuts land on one target leg.
  auto leg_branch = [&](const Skeleton& s, int limb) {
    for (const auto& b : s.branches)
      for (int n : {b.nodes.front(), b.nodes.back()})
        if ((s.nodes[static_cast<size_t>(n)].position - quadruped().tips[static_cast<size_t>(limb)])
                .norm() < 1e-9)
          return b.id;
    return -1;
  };
  const int bl = leg_branch(p.ss, 2), br = leg_branch(p.ss, 3);
  ASSERT_GE(bl, 0) << "front-left leg branch";
  ASSERT_GE(br, 0) << "front-right leg branch";
  const auto& left = p.ss.branches[static_cast<size_t>(bl)];
  const auto& right = p.ts.branches[static_cast<size_t>(br)];
  ASSERT_EQ(left.nodes.size(), right.nodes.size()) << "legs sampled alike";
  for (size_t i = 1; i + 1 < left.nodes.size(); ++i)
    p.match.source_to_target[static_cast<size_t>(left.nodes[i])] = {br, right.arc[i],
                                                                    Eigen::Vector3d::Zero()};
  SegmentReport report;
  const Segmentation seg =
      run_segment(SegmentOptions(), p.source, p.target, p.ss, p.ts, p.match, nullptr, &report);
  EXPECT_FALSE(report.dropped_cuts.empty()) << "the inconsistent cut is dropped";
  EXPECT_LT(seg.parts.size(), 8u) << "fewer parts";
  expect_valid_segmentation(seg, p.source, p.target, "quadruped with a bad map");
}
