// smooth + reproject: identity pairs map to the identity, rigid copies to the rigid motion,
// vertices without images are filled, overlap blends are continuous.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "../stages/reproject/reproject.h"
#include "../stages/smooth/smooth.h"
#include "common/aabb_tree.h"
#include "common/mean_value_weights.h"
#include "common/synthetic_shapes.h"

using namespace xparam;

namespace {

// Two parts of a capsule along X: x < +band and x > -band (overlap |x| < band).
Segmentation split_in_two(const Mesh& m, double band) {
  Segmentation seg;
  seg.source_vertices = seg.target_vertices = m.num_vertices();
  seg.source_faces = seg.target_faces = m.num_faces();
  for (int k = 0; k < 2; ++k) {
    Part p;
    p.id = k;
    for (int f = 0; f < m.num_faces(); ++f) {
      double x = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2)))(0) / 3.0;
      bool in = k == 0 ? x < band : x > -band;
      if (in) p.source.faces.push_back(f);
      bool core = k == 0 ? x < 0 : x >= 0;
      if (core) p.source.core_faces.push_back(f);
    }
    // Boundary: edges of the face set used once.
    std::map<std::pair<int, int>, int> count;
    for (int f : p.source.faces)
      for (int c = 0; c < 3; ++c) {
        int a = m.F(f, c), b = m.F(f, (c + 1) % 3);
        ++count[{std::min(a, b), std::max(a, b)}];
      }
    PartBoundary loop;
    std::set<int> bv;
    for (auto& [e, n] : count)
      if (n == 1) {
        bv.insert(e.first);
        bv.insert(e.second);
      }
    loop.vertices.assign(bv.begin(), bv.end());
    loop.open = true;
    p.source.boundaries.push_back(loop);
    p.target = p.source;
    seg.parts.push_back(p);
  }
  return seg;
}

// Images of the identity: vertex v -> the lowest face containing v, unit barycentric.
std::vector<PartImages> identity_images(const Mesh& m, const Segmentation& seg,
                                        const std::set<int>& without_image = {}) {
  std::vector<int> face_of(static_cast<size_t>(m.num_vertices()), -1);
  std::vector<int> corner(static_cast<size_t>(m.num_vertices()), 0);
  for (int f = m.num_faces() - 1; f >= 0; --f)
    for (int c = 0; c < 3; ++c) {
      face_of[static_cast<size_t>(m.F(f, c))] = f;
      corner[static_cast<size_t>(m.F(f, c))] = c;
    }
  std::vector<PartImages> out;
  for (const Part& p : seg.parts) {
    PartImages pi;
    std::set<int> vs;
    for (int f : p.source.faces)
      for (int c = 0; c < 3; ++c) vs.insert(m.F(f, c));
    for (int v : vs) {
      pi.vertices.push_back(v);
      bool none = without_image.count(v) > 0;
      pi.target_face.push_back(none ? -1 : face_of[static_cast<size_t>(v)]);
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      b[corner[static_cast<size_t>(v)]] = 1;
      pi.bary.push_back(b);
    }
    out.push_back(pi);
  }
  return out;
}

Eigen::SparseMatrix<double> mvc_matrix(const Mesh& m) {
  EdgeWeights w = mean_value_weights(m.V, m.F);
  normalize_rows(w);
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < w.num_vertices(); ++i)
    for (int e = w.offset[static_cast<size_t>(i)]; e < w.offset[static_cast<size_t>(i) + 1]; ++e)
      t.emplace_back(i, w.neighbor[static_cast<size_t>(e)], w.weight[static_cast<size_t>(e)]);
  Eigen::SparseMatrix<double> W(m.num_vertices(), m.num_vertices());
  W.setFromTriplets(t.begin(), t.end());
  return W;
}

}  // namespace

TEST(Smooth, IdenticalMeshesMapToIdentity) {
  Mesh m = make_capsule().mesh;
  Segmentation seg = split_in_two(m, 0.15);
  auto images = identity_images(m, seg);
  SmoothResult r = smooth_part_boundaries(m, m, seg, images, mvc_matrix(m), SmoothOptions());
  int blended = 0;
  for (auto s : r.status) blended += s == SmoothStatus::kBlended;
  EXPECT_GT(blended, 0) << "the overlap band should be solved";
  ReprojectResult rp = run_reproject(ReprojectOptions(), m, m, r.position);
  double diag = bbox_diagonal(m), worst = 0;
  for (int v = 0; v < m.num_vertices(); ++v)
    worst = std::max(worst, (rp.map.position[static_cast<size_t>(v)] - m.V.row(v).transpose()).norm());
  std::printf("identity pair: worst error %.3g of the diagonal\n", worst / diag);
  EXPECT_LT(worst / diag, 2e-5) << "identity pair: worst vertex error relative to the diagonal";
  for (int v = 0; v < m.num_vertices(); ++v) {
    if (r.status[static_cast<size_t>(v)] == SmoothStatus::kPartImage) {
      EXPECT_EQ((r.position.row(v) - m.V.row(v)).norm(), 0.0) << "single-part vertex " << v << " moved";
    }
  }
}

TEST(Smooth, RigidCopyMapsToRigidMotion) {
  Mesh m = make_capsule().mesh;
  Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Mesh t = m;
  for (int v = 0; v < m.num_vertices(); ++v)
    t.V.row(v) = (2.0 * R * m.V.row(v).transpose() + Eigen::Vector3d(1, -2, 0.5)).transpose();
  Segmentation seg = split_in_two(m, 0.15);
  auto images = identity_images(m, seg);  // same connectivity: vertex v -> v
  SmoothResult r = smooth_part_boundaries(m, t, seg, images, mvc_matrix(m), SmoothOptions());
  ReprojectResult rp = run_reproject(ReprojectOptions(), m, t, r.position);
  double diag = bbox_diagonal(t), worst = 0;
  for (int v = 0; v < m.num_vertices(); ++v)
    worst = std::max(worst, (rp.map.position[static_cast<size_t>(v)] - t.V.row(v).transpose()).norm());
  std::printf("rigid copy: worst error %.3g of the diagonal\n", worst / diag);
  EXPECT_LT(worst / diag, 2e-5) << "rigid copy: worst vertex error relative to the diagonal";
}

TEST(Smooth, FillsVerticesWithoutImage) {
  Mesh m = make_capsule().mesh;
  Segmentation seg = split_in_two(m, 0.15);
  // Drop the images of a patch of vertices inside part 1 (away from the band).
  std::set<int> hole;
  for (int v = 0; v < m.num_vertices(); ++v)
    if ((m.V.row(v) - Eigen::RowVector3d(0.8, 0.3, 0)).norm() < 0.12) hole.insert(v);
  ASSERT_GT(hole.size(), 3u) << "test patch is empty";
  auto images = identity_images(m, seg, hole);
  SmoothResult r = smooth_part_boundaries(m, m, seg, images, mvc_matrix(m), SmoothOptions());
  ReprojectResult rp = run_reproject(ReprojectOptions(), m, m, r.position);
  double mean_edge = 0.05;
  for (int v : hole) {
    EXPECT_EQ(r.status[static_cast<size_t>(v)], SmoothStatus::kFilled) << "vertex " << v << " status";
    EXPECT_LT((rp.map.position[static_cast<size_t>(v)] - m.V.row(v).transpose()).norm(), mean_edge)
        << "filled vertex " << v << " lands farther than an edge length from its true image";
  }
}

TEST(Smooth, OverlapBlendIsContinuous) {
  // Part 1's image is shifted along the capsule axis by s; across the band the blend must move
  // gradually from 0 to s (no jump larger than a fraction of s between neighbours).
  Mesh m = make_capsule().mesh;
  Segmentation seg = split_in_two(m, 0.2);
  auto images = identity_images(m, seg);
  const double s = 0.1;
  std::vector<PartImages> imgs = images;
  // Re-express part 1's images as points shifted by s along X, projected back to the surface.
  {
    AabbTree tree(m);
    for (size_t i = 0; i < imgs[1].vertices.size(); ++i) {
      const ClosestPoint cp =
          tree.closest_point(m.V.row(imgs[1].vertices[i]).transpose() + Eigen::Vector3d(s, 0, 0));
      imgs[1].target_face[i] = cp.face;
      imgs[1].bary[i] = cp.bary;
    }
  }
  SmoothResult r = smooth_part_boundaries(m, m, seg, imgs, mvc_matrix(m), SmoothOptions());
  // Along the band, displacement in x grows monotonically-ish: check neighbour jumps.
  double max_jump = 0;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      int a = m.F(f, c), b = m.F(f, (c + 1) % 3);
      if (std::abs(m.V(a, 0)) > 0.3 || std::abs(m.V(b, 0)) > 0.3) continue;
      double da = r.position(a, 0) - m.V(a, 0), db = r.position(b, 0) - m.V(b, 0);
      max_jump = std::max(max_jump, std::abs(da - db));
    }
  EXPECT_LT(max_jump, 0.5 * s) << "displacement jumps across the overlap band (seam)";
}
