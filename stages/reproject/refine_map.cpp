#include "refine_map.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <future>
#include <string>
#include <thread>

#include "common/cotangent_laplacian.h"
#include "common/errors.h"
#include "common/map_orientation.h"
#include "common/parallel_for.h"
#include "common/vertex_faces.h"

namespace xparam {

namespace {

/// See min_area2 in refine_map.
constexpr double kCollapsedArea = 1e-4;

/// Work items per chunk of for_chunks.
constexpr int kChunk = 2048;
/// Faces per chunk where the guard re-tests the faces around reverted vertices: a few hundred
/// faces a round, about 27 rounds an iteration on the 19k horse, which in chunks of kChunk
/// ran on one core.
constexpr int kRecheckChunk = 128;
int chunk_count(int n) { return xparam::chunk_count(n, kChunk); }

/// work(begin, end, chunk) over the chunks of [0, n) (parallel_for_chunks; threads <= 0: all
/// cores; the result does not depend on the thread count).
void for_chunks(int n, int threads, const std::function<void(int, int, int)>& work) {
  parallel_for_chunks(n, kChunk, threads, work);
}

/// solver.solve(B), one column per thread (each column is solved as in the block solve, so the
/// result does not depend on the thread count).
Eigen::MatrixXd solve_columns(const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>& solver,
                              const Eigen::MatrixXd& B, int threads) {
  if (threads <= 0) threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  Eigen::MatrixXd X(B.rows(), B.cols());
  parallel_for(static_cast<int>(B.cols()), threads,
               [&](int c) { X.col(c) = solver.solve(B.col(c)); });
  return X;
}

/// An orthonormal frame of the plane of (p0, p1, p2): columns e1 (along p1 - p0), e2, normal.
/// False for a degenerate triangle.
bool plane_frame(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                 Eigen::Matrix3d& frame) {
  const Eigen::Vector3d u = p1 - p0, n = u.cross(p2 - p0);
  const double lu = u.norm(), ln = n.norm();
  if (!(lu > 0) || !(ln > 0)) return false;
  frame.col(0) = u / lu;
  frame.col(2) = n / ln;
  frame.col(1) = frame.col(2).cross(frame.col(0));
  return true;
}

/// The target faces around every face (sharing a vertex with it), with a bounding sphere per
/// face, for closest_point_near.
struct TargetNeighbourhood {
  std::vector<int> offset, face;
  std::vector<Eigen::Vector3d> center;
  std::vector<double> radius;
  explicit TargetNeighbourhood(const Mesh& t) : offset(static_cast<size_t>(t.num_faces()) + 1, 0) {
    const VertexFaces vf(t.F, t.num_vertices());
    std::vector<int> around;
    for (int f = 0; f < t.num_faces(); ++f) {
      around.clear();
      for (int k = 0; k < 3; ++k)
        vf.each(t.F(f, k), [&](int g) {
          if (g != f) around.push_back(g);
        });
      std::sort(around.begin(), around.end());
      around.erase(std::unique(around.begin(), around.end()), around.end());
      face.insert(face.end(), around.begin(), around.end());
      offset[static_cast<size_t>(f) + 1] = static_cast<int>(face.size());
      const Eigen::Vector3d c =
          (t.V.row(t.F(f, 0)) + t.V.row(t.F(f, 1)) + t.V.row(t.F(f, 2))).transpose() / 3.0;
      double r = 0;
      for (int k = 0; k < 3; ++k) r = std::max(r, (t.V.row(t.F(f, k)).transpose() - c).norm());
      center.push_back(c);
      radius.push_back(r);
    }
  }
};

/// The closest point to q on the target sheet around `start`: a descent over faces sharing a
/// vertex with the current best one. The images move a few edges per iteration, so this is
/// the tree's answer at a fraction of its cost where the surface is smooth; where it is not
/// (the tip of a thin ear, with its other side a fraction of an edge away) the descent stays
/// on the image's own side, where the tree's answer would flip its triangles.
ClosestPoint closest_point_near(const AabbTree& tree, const TargetNeighbourhood& nb,
                                const Eigen::Vector3d& q, int start) {
  ClosestPoint best = tree.face_distance(q, start);
  for (int step = 0; step < 64; ++step) {
    const int from = best.face;
    for (int i = nb.offset[static_cast<size_t>(from)]; i < nb.offset[static_cast<size_t>(from) + 1];
         ++i) {
      const int g = nb.face[static_cast<size_t>(i)];
      // Lower bound from the face's bounding sphere.
      const double lb =
          (q - nb.center[static_cast<size_t>(g)]).norm() - nb.radius[static_cast<size_t>(g)];
      if (lb > 0 && lb * lb > best.sq_distance) continue;
      const ClosestPoint c = tree.face_distance(q, g);
      if (c.sq_distance < best.sq_distance || (c.sq_distance == best.sq_distance && g < best.face))
        best = c;
    }
    if (best.face == from) break;
  }
  return best;
}

/// True if the image of face f is collapsed (twice its area, squared, at most min_area2(f)) or
/// flipped by the evaluation's test (image_triangle_flipped). (The corners' faces do not
/// settle it: where an image triangle's chord crosses a thin part its centroid is
/// nearer the other side; on horse0->horse5 a test of the corners alone missed 13-36 flips.)
/// `hint`: the face found for this triangle last time (-1: none), updated; it only speeds up
/// the search (the tree's answer does not depend on it).
bool bad_face(const Eigen::MatrixXi& F, int f, const std::vector<ClosestPoint>& img,
              const Eigen::VectorXd& min_area2, const AabbTree& tree,
              const Eigen::MatrixXd& normals, int& hint) {
  const ClosestPoint& a = img[static_cast<size_t>(F(f, 0))];
  const ClosestPoint& b = img[static_cast<size_t>(F(f, 1))];
  const ClosestPoint& c = img[static_cast<size_t>(F(f, 2))];
  if (!((b.point - a.point).cross(c.point - a.point).squaredNorm() > min_area2(f))) return true;
  return image_triangle_flipped(tree, normals, a.point, b.point, c.point, hint >= 0 ? hint : a.face,
                                &hint);
}

}  // namespace

RefineStats refine_map(const RefineOptions& options, const Mesh& source, const Mesh& target,
                       const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                       std::vector<ClosestPoint>& images, std::vector<char>* flipped) {
  if (options.iterations < 0)
    throw UsageError("refine_map: iterations must be >= 0, got " +
                     std::to_string(options.iterations));
  if (!(options.surface_weight > 0))
    throw UsageError("refine_map: surface_weight must be > 0, got " +
                     std::to_string(options.surface_weight));
  if (!(options.normal_weight >= 0))
    throw UsageError("refine_map: normal_weight must be >= 0, got " +
                     std::to_string(options.normal_weight));
  if (options.cg_iterations < 1)
    throw UsageError("refine_map: cg_iterations must be >= 1, got " +
                     std::to_string(options.cg_iterations));
  if (!(options.max_bad_fraction >= 0))
    throw UsageError("refine_map: max_bad_fraction must be >= 0, got " +
                     std::to_string(options.max_bad_fraction));
  if (options.anderson < 0)
    throw UsageError("refine_map: anderson must be >= 0, got " + std::to_string(options.anderson));
  if (!(options.max_step > 0))
    throw UsageError("refine_map: max_step must be > 0, got " + std::to_string(options.max_step));
  const int n = source.num_vertices();
  if (static_cast<int>(images.size()) != n)
    throw AlgorithmError("refine_map: " + std::to_string(images.size()) +
                         " images for a source of " + std::to_string(n) + " vertices");
  RefineStats stats;
  const bool flags_given = flipped && flipped->size() == static_cast<size_t>(source.num_faces());
  if (options.iterations == 0 || n == 0 || source.num_faces() == 0) {
    if (flipped && !flags_given)
      count_flipped_images(source.F, images, tree, target_normals, flipped);
    return stats;
  }

  const double area_s = surface_area(source), area_t = surface_area(target);
  if (!(area_s > 0) || !(area_t > 0)) throw AlgorithmError("refine_map: zero-area mesh");
  const double scale = std::sqrt(area_t / area_s);
  const Eigen::MatrixXd Vs = source.V * scale;
  const Eigen::MatrixXi& F = source.F;
  const int nf = source.num_faces();
  const Eigen::MatrixXd cot = cotangent_angles(Vs, F);

  // An image triangle below kCollapsedArea of its (scaled) source triangle's area counts as
  // collapsed: projections onto a target corner can put two corners on one point.
  Eigen::VectorXd min_area2(nf);
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d p0 = Vs.row(F(f, 0)), p1 = Vs.row(F(f, 1)), p2 = Vs.row(F(f, 2));
    min_area2(f) = std::pow(kCollapsedArea * (p1 - p0).cross(p2 - p0).norm(), 2);
  }
  auto area2 = [&](int f) {
    const Eigen::Vector3d& a = images[static_cast<size_t>(F(f, 0))].point;
    return (images[static_cast<size_t>(F(f, 1))].point - a)
        .cross(images[static_cast<size_t>(F(f, 2))].point - a)
        .squaredNorm();
  };
  std::vector<char> bad(static_cast<size_t>(nf), 0);
  std::vector<int> hint(static_cast<size_t>(nf), -1);
  for_chunks(nf, options.threads, [&](int b, int e, int) {
    for (int f = b; f < e; ++f) {
      // A face that is not collapsed has area, so its flipped_image_faces flag is bad_face's.
      if (flags_given)
        bad[static_cast<size_t>(f)] =
            !(area2(f) > min_area2(f)) ? 1 : (*flipped)[static_cast<size_t>(f)];
      else
        bad[static_cast<size_t>(f)] =
            bad_face(F, f, images, min_area2, tree, target_normals, hint[static_cast<size_t>(f)])
                ? 1
                : 0;
    }
  });
  // flipped_image_faces of the final images from the bad flags: zero-area faces are not
  // flipped there, faces bad but not collapsed are, collapsed ones with area are tested.
  auto flipped_from_bad = [&] {
    if (!flipped) return;
    flipped->assign(static_cast<size_t>(nf), 0);
    for_chunks(nf, options.threads, [&](int b, int e, int) {
      for (int f = b; f < e; ++f) {
        if (!bad[static_cast<size_t>(f)]) continue;
        const double a2 = area2(f);
        if (a2 == 0.0) continue;
        (*flipped)[static_cast<size_t>(f)] =
            a2 > min_area2(f) || image_triangle_flipped(tree, target_normals,
                                                        images[static_cast<size_t>(F(f, 0))].point,
                                                        images[static_cast<size_t>(F(f, 1))].point,
                                                        images[static_cast<size_t>(F(f, 2))].point,
                                                        images[static_cast<size_t>(F(f, 0))].face)
                ? 1
                : 0;
      }
    });
  };
  for (char b : bad) stats.bad_before += b;
  if (stats.bad_before > options.max_bad_fraction * nf) {
    stats.skipped = true;
    stats.bad_after = stats.bad_before;
    if (!flags_given) flipped_from_bad();
    return stats;
  }

  // System matrix: the (positive semi-definite) cotangent Laplacian plus the surface pull. With
  // an anisotropic pull (normal_weight) the system changes with the images' normals; it is
  // solved by conjugate gradients preconditioned with the isotropic matrix at the geometric mean
  // of the two weights (pre-factored once).
  const Eigen::VectorXd areas = mixed_voronoi_areas(Vs, F);
  const double mean_area = areas.sum() / n;
  const double w_t = options.surface_weight;
  const double w_n = options.normal_weight > 0 ? options.normal_weight : w_t;
  const bool anisotropic = w_n != w_t;
  const Eigen::VectorXd rel_area = areas / mean_area;
  const Eigen::VectorXd pull = w_t * rel_area;
  const Eigen::VectorXd pull_n = w_n * rel_area;
  // The target's face neighbourhoods (for closest_point_near) are built on another core while
  // the system is assembled and factorised.
  auto nb_future =
      std::async(std::launch::async, [&target] { return TargetNeighbourhood(target); });
  const Eigen::SparseMatrix<double> L = -cotangent_laplacian(Vs, F);
  Eigen::SparseMatrix<double> A = L;
  const double w_pre = anisotropic ? std::sqrt(w_t * w_n) : w_t;
  for (int i = 0; i < n; ++i) A.coeffRef(i, i) += w_pre * rel_area(i);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success)
    throw AlgorithmError("refine_map: factorisation of the system failed");

  const double edge_t = mean_edge_length(target);
  const double max_step = options.max_step * edge_t;
  Eigen::MatrixXd y(n, 3);
  for (int i = 0; i < n; ++i) y.row(i) = images[static_cast<size_t>(i)].point.transpose();
  const Eigen::MatrixXd y0 = y;

  std::vector<Eigen::Matrix3d> rot(static_cast<size_t>(nf));
  auto local_step = [&](const Eigen::MatrixXd& x) {
    // Returns the ARAP energy of x (with the rotations fitted to it).
    std::vector<double> chunk_energy(static_cast<size_t>(chunk_count(nf)), 0.0);
    for_chunks(nf, options.threads, [&](int b, int e, int chunk) {
      double en = 0;
      for (int f = b; f < e; ++f) {
        // The best rotation maps the source triangle's plane onto the image's (normal to
        // normal) and turns it in that plane by the angle that best aligns the weighted edges.
        const int a = F(f, 0), b2 = F(f, 1), c = F(f, 2);
        Eigen::Matrix3d fs, fi;
        Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
        if (plane_frame(Vs.row(a).transpose(), Vs.row(b2).transpose(), Vs.row(c).transpose(), fs) &&
            plane_frame(x.row(a).transpose(), x.row(b2).transpose(), x.row(c).transpose(), fi)) {
          double cs = 0, sn = 0;
          for (int k = 0; k < 3; ++k) {
            const int i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
            const Eigen::Vector3d es = (Vs.row(i) - Vs.row(j)).transpose();
            const Eigen::Vector3d ei = (x.row(i) - x.row(j)).transpose();
            const double w = 0.5 * cot(f, k);
            const double sx = es.dot(fs.col(0)), sy = es.dot(fs.col(1));
            const double ix = ei.dot(fi.col(0)), iy = ei.dot(fi.col(1));
            cs += w * (sx * ix + sy * iy);
            sn += w * (sx * iy - sy * ix);
          }
          const double th = std::atan2(sn, cs);
          Eigen::Matrix3d turn = Eigen::Matrix3d::Identity();
          turn(0, 0) = std::cos(th);
          turn(0, 1) = -std::sin(th);
          turn(1, 0) = std::sin(th);
          turn(1, 1) = std::cos(th);
          R = fi * turn * fs.transpose();
        }
        rot[static_cast<size_t>(f)] = R;
        for (int k = 0; k < 3; ++k) {
          const int i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
          const Eigen::Vector3d es = (Vs.row(i) - Vs.row(j)).transpose();
          const Eigen::Vector3d ei = (x.row(i) - x.row(j)).transpose();
          en += 0.5 * cot(f, k) * (ei - R * es).squaredNorm();
        }
      }
      chunk_energy[static_cast<size_t>(chunk)] = en;
    });
    double en = 0;
    for (double c : chunk_energy) en += c;
    return en / area_t;
  };

  stats.energy_before = local_step(y);
  const VertexFaces adjacency(F, n);
  const TargetNeighbourhood nb = nb_future.get();
  // Projects the solve's positions x onto the target (cand) and undoes every move that turns a
  // face bad (now: the faces' new states).
  auto project_guarded = [&](const Eigen::MatrixXd& x, std::vector<ClosestPoint>& cand,
                             std::vector<char>& now) {
    if (!x.allFinite()) throw AlgorithmError("refine_map: the solve gave non-finite positions");
    // Candidate images; a projection that jumps (to a touching surface) is not taken.
    cand = images;
    std::vector<int> rejected_chunk(static_cast<size_t>(chunk_count(n)), 0);
    for_chunks(n, options.threads, [&](int b, int e, int chunk) {
      for (int i = b; i < e; ++i) {
        const ClosestPoint& img = images[static_cast<size_t>(i)];
        const Eigen::Vector3d q = x.row(i).transpose();
        const ClosestPoint c = closest_point_near(tree, nb, q, img.face);
        if ((c.point - img.point).norm() > max_step) {
          ++rejected_chunk[static_cast<size_t>(chunk)];
          continue;
        }
        cand[static_cast<size_t>(i)] = c;
      }
    });
    for (int r : rejected_chunk) stats.rejected_jumps += r;
    // A face whose corners all keep their images keeps its state (the test is a function of
    // the three images): it is not tested again.
    auto unchanged = [&](int f) {
      for (int k = 0; k < 3; ++k) {
        const ClosestPoint& c = cand[static_cast<size_t>(F(f, k))];
        const ClosestPoint& o = images[static_cast<size_t>(F(f, k))];
        if (c.face != o.face || c.point != o.point) return false;
      }
      return true;
    };
    auto state_of = [&](int f) -> char {
      if (unchanged(f)) return bad[static_cast<size_t>(f)];
      return bad_face(F, f, cand, min_area2, tree, target_normals, hint[static_cast<size_t>(f)])
                 ? 1
                 : 0;
    };
    // No new flipped or degenerate image triangle: the vertices of every face that turns bad
    // keep their images, until no face turns bad (at worst every vertex keeps its image).
    now.assign(static_cast<size_t>(nf), 0);
    for_chunks(nf, options.threads, [&](int b, int e, int) {
      for (int f = b; f < e; ++f) now[static_cast<size_t>(f)] = state_of(f);
    });
    std::vector<int> check;
    for (int f = 0; f < nf; ++f)
      if (now[static_cast<size_t>(f)] && !bad[static_cast<size_t>(f)]) check.push_back(f);
    // A corner of a face that turns bad first retreats halfway (re-projected near its old
    // image; options.half_steps), and only if that still leaves a bad face keeps its image.
    std::vector<char> halved(options.half_steps ? static_cast<size_t>(n) : 0, 0);
    // Per round, the corners of the faces that turned bad: met once and not halved before, a
    // corner is halved; met again in the round (or halved before), it keeps its image. The
    // halved positions are projected on all cores (a serial walk over the faces decides what
    // happens to each corner first; the outcome does not depend on the order of the walk).
    std::vector<int> met(static_cast<size_t>(n), 0);  // encounters in this round
    std::vector<int> halving;                         // corners to halve, first meeting order
    std::vector<ClosestPoint> halved_to;
    while (!check.empty()) {
      std::vector<int> reverted;
      halving.clear();
      for (int f : check)
        if (now[static_cast<size_t>(f)] && !bad[static_cast<size_t>(f)])
          for (int k = 0; k < 3; ++k) {
            const int v = F(f, k);
            ClosestPoint& c = cand[static_cast<size_t>(v)];
            const ClosestPoint& o = images[static_cast<size_t>(v)];
            if (c.face == o.face && c.point == o.point) continue;
            if (++met[static_cast<size_t>(v)] > 1) continue;  // settled after the walk
            if (options.half_steps && !halved[static_cast<size_t>(v)]) {
              halved[static_cast<size_t>(v)] = 1;
              halving.push_back(v);
            } else {
              c = o;
              reverted.push_back(v);
            }
          }
      halved_to.resize(halving.size());
      parallel_for_chunks(
          static_cast<int>(halving.size()), kRecheckChunk, options.threads, [&](int b, int e, int) {
            for (int h = b; h < e; ++h) {
              const int v = halving[static_cast<size_t>(h)];
              const ClosestPoint& o = images[static_cast<size_t>(v)];
              halved_to[static_cast<size_t>(h)] = closest_point_near(
                  tree, nb, 0.5 * (cand[static_cast<size_t>(v)].point + o.point), o.face);
            }
          });
      for (size_t h = 0; h < halving.size(); ++h) {
        const int v = halving[h];
        ClosestPoint& c = cand[static_cast<size_t>(v)];
        const ClosestPoint& o = images[static_cast<size_t>(v)];
        c = halved_to[h];
        reverted.push_back(v);
        // Met again after the halving: the halved image is undone too (if it differs).
        if (met[static_cast<size_t>(v)] > 1 && (c.face != o.face || c.point != o.point)) {
          c = o;
          reverted.push_back(v);
        }
      }
      for (int f : check)
        for (int k = 0; k < 3; ++k) met[static_cast<size_t>(F(f, k))] = 0;
      stats.reverted += static_cast<int>(reverted.size());
      std::vector<int> faces;
      for (int v : reverted) adjacency.each(v, [&](int f) { faces.push_back(f); });
      std::sort(faces.begin(), faces.end());
      faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
      check.clear();
      parallel_for_chunks(static_cast<int>(faces.size()), kRecheckChunk, options.threads,
                          [&](int b, int e, int) {
                            for (int k = b; k < e; ++k) {
                              const size_t f = static_cast<size_t>(faces[static_cast<size_t>(k)]);
                              now[f] = state_of(static_cast<int>(f));
                            }
                          });
      for (int f : faces)
        if (now[static_cast<size_t>(f)] && !bad[static_cast<size_t>(f)]) check.push_back(f);
      if (reverted.empty()) break;  // only faces whose corners all kept their images: bad before
    }
  };
  Eigen::MatrixXd rhs(n, 3);
  double energy = stats.energy_before;
  std::vector<Eigen::MatrixXd> dG, dF;
  Eigen::MatrixXd g_prev, f_prev;
  bool have_prev = false;
  // The rotated source edges of every face, then their sums per vertex: each vertex adds its
  // faces' terms in ascending face and side order (the order of a serial loop over the faces),
  // so the sums do not depend on the thread count.
  std::vector<Eigen::Vector3d> edge_term(static_cast<size_t>(3 * nf));
  for (int it = 0; it < options.iterations; ++it) {
    for_chunks(nf, options.threads, [&](int b, int e, int) {
      for (int f = b; f < e; ++f)
        for (int k = 0; k < 3; ++k) {
          const int i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
          edge_term[static_cast<size_t>(3 * f + k)] =
              0.5 * cot(f, k) * (rot[static_cast<size_t>(f)] * (Vs.row(i) - Vs.row(j)).transpose());
        }
    });
    for_chunks(n, options.threads, [&](int b, int e, int) {
      for (int i = b; i < e; ++i) {
        Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
        adjacency.each(i, [&](int f) {
          for (int k = 0; k < 3; ++k) {
            const Eigen::Vector3d& r = edge_term[static_cast<size_t>(3 * f + k)];
            if (F(f, (k + 1) % 3) == i) sum += r.transpose();
            if (F(f, (k + 2) % 3) == i) sum -= r.transpose();
          }
        });
        rhs.row(i) = sum;
      }
    });
    Eigen::MatrixXd x;
    if (!anisotropic) {
      for (int i = 0; i < n; ++i) rhs.row(i) += pull(i) * y.row(i);
      x = solve_columns(solver, rhs, options.threads);
    } else {
      // D(X)_i = pull_t X_i + (pull_n - pull_t) (n_i . X_i) n_i, n_i the image's face normal.
      Eigen::MatrixXd nrm(n, 3);
      for (int i = 0; i < n; ++i)
        nrm.row(i) = target_normals.row(images[static_cast<size_t>(i)].face);
      auto pull_of = [&](const Eigen::MatrixXd& X) {
        Eigen::MatrixXd D(n, 3);
        for (int i = 0; i < n; ++i)
          D.row(i) =
              pull(i) * X.row(i) + (pull_n(i) - pull(i)) * X.row(i).dot(nrm.row(i)) * nrm.row(i);
        return D;
      };
      rhs += pull_of(y);
      x = y;
      Eigen::MatrixXd r = rhs - L * x - pull_of(x);
      Eigen::MatrixXd z = solve_columns(solver, r, options.threads);
      Eigen::MatrixXd d = z;
      double rz = (r.array() * z.array()).sum();
      for (int k = 0; k < options.cg_iterations && rz > 0; ++k) {
        const Eigen::MatrixXd Ad = L * d + pull_of(d);
        const double dAd = (d.array() * Ad.array()).sum();
        if (!(dAd > 0)) break;
        const double alpha = rz / dAd;
        x += alpha * d;
        r -= alpha * Ad;
        z = solve_columns(solver, r, options.threads);
        const double rz_new = (r.array() * z.array()).sum();
        d = z + (rz_new / rz) * d;
        rz = rz_new;
      }
    }
    // Anderson acceleration of the fixed-point iteration y -> solve(y) (Walker & Ni 2011; for
    // local-global solvers, Peng et al. 2018): the next positions mix the last solves so the
    // residuals' combination is least; kept only if the ARAP energy goes down.
    bool mixed = false;
    Eigen::MatrixXd x_plain;
    if (options.anderson > 0) {
      const Eigen::MatrixXd f = x - y;
      if (have_prev) {
        dG.push_back(x - g_prev);
        dF.push_back(f - f_prev);
        if (static_cast<int>(dG.size()) > options.anderson) {
          dG.erase(dG.begin());
          dF.erase(dF.begin());
        }
      }
      g_prev = x;
      f_prev = f;
      have_prev = true;
      const int m = static_cast<int>(dF.size());
      if (m > 0) {
        Eigen::MatrixXd M(m, m);
        Eigen::VectorXd b(m);
        for (int a = 0; a < m; ++a) {
          b(a) = (dF[static_cast<size_t>(a)].array() * f.array()).sum();
          for (int c = 0; c <= a; ++c)
            M(a, c) = M(c, a) =
                (dF[static_cast<size_t>(a)].array() * dF[static_cast<size_t>(c)].array()).sum();
        }
        M.diagonal().array() += 1e-10 * (M.diagonal().maxCoeff() + 1e-300);
        const Eigen::VectorXd theta = M.ldlt().solve(b);
        if (theta.allFinite()) {
          x_plain = x;
          for (int a = 0; a < m; ++a) x -= theta(a) * dG[static_cast<size_t>(a)];
          mixed = true;
        }
      }
    }
    std::vector<ClosestPoint> cand;
    std::vector<char> now;
    project_guarded(x, cand, now);
    images.swap(cand);  // cand and now keep the previous images and states
    bad.swap(now);
    for (int i = 0; i < n; ++i) y.row(i) = images[static_cast<size_t>(i)].point.transpose();
    double en = local_step(y);
    if (mixed && !(en < energy)) {
      // The mixed step raised the energy: take the plain one and restart the history.
      images.swap(cand);
      bad.swap(now);
      project_guarded(x_plain, cand, now);
      images.swap(cand);
      bad.swap(now);
      for (int i = 0; i < n; ++i) y.row(i) = images[static_cast<size_t>(i)].point.transpose();
      en = local_step(y);
      dG.clear();
      dF.clear();
      have_prev = false;
      ++stats.anderson_rejected;
    }
    energy = en;
    stats.iterations = it + 1;
    stats.energy_after = en;
  }
  for (char b : bad) stats.bad_after += b;
  flipped_from_bad();
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double d = (y.row(i) - y0.row(i)).norm() / edge_t;
    sum += d;
    stats.max_move = std::max(stats.max_move, d);
  }
  stats.mean_move = sum / n;
  return stats;
}

}  // namespace xparam
