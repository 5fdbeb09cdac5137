#include "common/untangle_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/errors.h"
#include "common/map_orientation.h"
#include "common/mean_value_weights.h"
#include "common/untangle_in_charts.h"
#include "common/vertex_faces.h"

namespace xparam {
namespace {

// Flipped or zero-area image triangles among the faces around source vertex v when v's image
// is at p.
// Counting stops at `limit`.
int incident_flips(int v, const Eigen::Vector3d& p, int p_face, const Mesh& source,
                   const VertexFaces& sf, const std::vector<ClosestPoint>& images,
                   const AabbTree& tree, const Eigen::MatrixXd& normals, int limit,
                   long long* queries) {
  int n = 0;
  sf.each(v, [&](int f) {
    if (n >= limit) return;
    ++*queries;
    Eigen::Vector3d q[3];
    int hint = -1;
    for (int k = 0; k < 3; ++k) {
      const int u = source.F(f, k);
      q[k] = u == v ? p : images[static_cast<size_t>(u)].point;
      if (k == 0) hint = u == v ? p_face : images[static_cast<size_t>(u)].face;
    }
    if ((q[1] - q[0]).cross(q[2] - q[0]).squaredNorm() == 0.0 ||
        image_triangle_flipped(tree, normals, q[0], q[1], q[2], hint))
      ++n;
  });
  return n;
}

// Relocates the vertices of flipped faces (see the header). Returns the moves accepted.
int relocate(const UntangleOptions& options, const Mesh& source, const Mesh& target,
             const VertexFaces& sf, const VertexFaces& tf, const EdgeWeights& w,
             const std::vector<char>& flags, const AabbTree& tree, const Eigen::MatrixXd& normals,
             std::vector<ClosestPoint>& images, std::vector<int>* moved, long long* queries,
             long long budget, double target_edge) {
  std::vector<int> verts;
  for (Eigen::Index f = 0; f < source.F.rows(); ++f)
    if (flags[static_cast<size_t>(f)])
      for (int k = 0; k < 3; ++k) verts.push_back(source.F(f, k));
  std::sort(verts.begin(), verts.end());
  verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
  struct Candidate {
    double dist;
    int face;
    Eigen::Vector3d bary, point;
  };
  std::vector<Candidate> cands;
  std::vector<int> ring, seen_mark(static_cast<size_t>(target.num_faces()), -1);
  int accepted = 0, stamp = 0;
  for (int v : verts) {
    if (*queries > budget) break;
    ClosestPoint& img = images[static_cast<size_t>(v)];
    const int now = incident_flips(v, img.point, img.face, source, sf, images, tree, normals,
                                   std::numeric_limits<int>::max(), queries);
    if (now == 0) continue;
    Eigen::Vector3d avg = Eigen::Vector3d::Zero();
    for (int e = w.offset[static_cast<size_t>(v)]; e < w.offset[static_cast<size_t>(v) + 1]; ++e)
      avg += w.weight[static_cast<size_t>(e)] *
             images[static_cast<size_t>(w.neighbor[static_cast<size_t>(e)])].point;
    // Target faces within search_rings rings (through shared vertices) of the current face.
    ++stamp;
    ring.assign(1, img.face);
    seen_mark[static_cast<size_t>(img.face)] = stamp;
    size_t begin = 0;
    // Coarse sources on fine targets: search as far as the vertex's image edges reach.
    double reach = 0;
    int deg = 0;
    for (int e = w.offset[static_cast<size_t>(v)]; e < w.offset[static_cast<size_t>(v) + 1];
         ++e, ++deg)
      reach += (images[static_cast<size_t>(w.neighbor[static_cast<size_t>(e)])].point - img.point)
                   .norm();
    const int rings =
        std::max(options.search_rings,
                 std::min(options.max_search_rings,
                          deg > 0 ? static_cast<int>(std::ceil(reach / deg / target_edge)) : 0));
    for (int r = 0; r < rings; ++r) {
      const size_t end = ring.size();
      for (size_t i = begin; i < end; ++i)
        for (int k = 0; k < 3; ++k)
          tf.each(target.F(ring[i], k), [&](int g) {
            if (seen_mark[static_cast<size_t>(g)] != stamp) {
              seen_mark[static_cast<size_t>(g)] = stamp;
              ring.push_back(g);
            }
          });
      begin = end;
    }
    // Candidates sorted by distance to the average: the first one with fewer flips than every
    // earlier one wins ties, so evaluation stops as soon as a flip-free candidate is found and
    // counting stops as soon as a candidate cannot beat the best so far.
    cands.clear();
    {
      const ClosestPoint cp = tree.closest_point(avg, img.face);
      if (cp.face >= 0)
        cands.push_back({(cp.point - avg).squaredNorm(), cp.face, cp.bary, cp.point});
    }
    for (int g : ring) {
      for (int k = -1; k < 3; ++k) {
        Eigen::Vector3d b = Eigen::Vector3d::Constant(k < 0 ? 1.0 / 3.0 : 1.0 / 6.0);
        if (k >= 0) b[k] = 2.0 / 3.0;
        const Eigen::Vector3d p = b[0] * target.V.row(target.F(g, 0)).transpose() +
                                  b[1] * target.V.row(target.F(g, 1)).transpose() +
                                  b[2] * target.V.row(target.F(g, 2)).transpose();
        cands.push_back({(p - avg).squaredNorm(), g, b, p});
      }
    }
    // Fine candidates where the vertex's image edges are shorter than the target's mean edge:
    // short moves along the surface toward each neighbour's image and toward the average (such
    // small image triangles need steps below a target face).
    if (options.fine_candidates && deg > 0 && reach / deg < target_edge) {
      auto add_toward = [&](const Eigen::Vector3d& q) {
        const ClosestPoint cp = tree.closest_point(q, img.face);
        ++*queries;
        if (cp.face >= 0)
          cands.push_back({(cp.point - avg).squaredNorm(), cp.face, cp.bary, cp.point});
      };
      for (double t : {0.25, 0.5, 0.75}) add_toward(img.point + t * (avg - img.point));
      for (int e = w.offset[static_cast<size_t>(v)]; e < w.offset[static_cast<size_t>(v) + 1]; ++e)
        for (double t : {0.15, 0.35}) {
          const Eigen::Vector3d& nb =
              images[static_cast<size_t>(w.neighbor[static_cast<size_t>(e)])].point;
          add_toward(img.point + t * (nb - img.point));
        }
    }
    std::stable_sort(cands.begin(), cands.end(),
                     [](const Candidate& a, const Candidate& b) { return a.dist < b.dist; });
    ClosestPoint best = img;
    int best_flips = now;
    if (cands.size() > static_cast<size_t>(options.max_candidates))
      cands.resize(static_cast<size_t>(options.max_candidates));
    for (const Candidate& c : cands) {
      const int fl = incident_flips(v, c.point, c.face, source, sf, images, tree, normals,
                                    best_flips, queries);
      if (fl < best_flips) {
        best_flips = fl;
        best.face = c.face;
        best.bary = c.bary;
        best.point = c.point;
        best.sq_distance = 0.0;
        if (fl == 0) break;
      }
    }
    if (best_flips < now) {
      img = best;
      ++accepted;
      moved->push_back(v);
    }
  }
  return accepted;
}

// One pass: charts, smoothing/relocation rounds, charts again.
UntangleStats untangle_pass(const UntangleOptions& options, const Mesh& source, const Mesh& target,
                            const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                            std::vector<ClosestPoint>& images) {
  const int nv = source.num_vertices();
  if (static_cast<int>(images.size()) != nv)
    throw AlgorithmError("untangle_map: " + std::to_string(images.size()) + " images for " +
                         std::to_string(nv) + " source vertices");
  if (options.max_rounds < 0 || options.rings < 0 || options.grow_every < 1 ||
      options.max_rings < options.rings || options.passes < 1 || options.search_rings < 0 ||
      options.repeats < 1 || !(options.repeat_max_fraction >= 0))
    throw UsageError(
        "untangle_map: invalid options (need max_rounds >= 0, 0 <= rings <= "
        "max_rings, grow_every >= 1, passes >= 1, search_rings >= 0, repeats >= 1, "
        "repeat_max_fraction >= 0)");
  UntangleStats st;
  std::vector<char> flags;
  st.flipped_before = count_flipped_images(source.F, images, tree, target_normals, &flags);
  st.flipped_after = st.flipped_before;
  if (st.flipped_before == 0) return st;
  const std::vector<ClosestPoint> input = images;
  // Charts first (they unfold whole tangles at once), the rounds on what they leave, then the
  // charts again on what the rounds leave.
  st.chart = untangle_in_charts(options.chart, source, target, tree, target_normals, images);
  int flips = count_flipped_images(source.F, images, tree, target_normals, &flags);
  auto finish = [&] {
    if (st.chart.flipped_after > 0 && flips > 0) {
      const ChartUntangleStats again =
          untangle_in_charts(options.chart, source, target, tree, target_normals, images);
      st.chart.clusters += again.clusters;
      st.chart.accepted += again.accepted;
      st.chart.skipped_not_disk += again.skipped_not_disk;
      st.chart.stuck_in_chart += again.stuck_in_chart;
      st.chart.optimised += again.optimised;
      st.chart.optimised_untangled += again.optimised_untangled;
      st.chart.worse_in_3d += again.worse_in_3d;
      st.chart.moved_too_far += again.moved_too_far;
      st.chart.flipped_after = again.flipped_after;
      st.chart.work += again.work;
      st.chart.budget_exhausted = st.chart.budget_exhausted || again.budget_exhausted;
    }
    st.flipped_after = count_flipped_images(source.F, images, tree, target_normals, &flags);
    for (int v = 0; v < nv; ++v)
      if (images[static_cast<size_t>(v)].face != input[static_cast<size_t>(v)].face ||
          images[static_cast<size_t>(v)].point != input[static_cast<size_t>(v)].point)
        ++st.moved_vertices;
    return st;
  };
  if (flips == 0 || options.max_rounds == 0) return finish();

  EdgeWeights w = mean_value_weights(source.V, source.F);
  normalize_rows(w);
  const VertexFaces sf(source.F, nv), tf(target.F, target.num_vertices());
  long long queries = 0;
  double target_edge = mean_edge_length(target);
  if (!(target_edge > 0)) target_edge = 1.0;
  const long long budget =
      std::max(static_cast<long long>(options.query_budget) * std::max(nv, target.num_vertices()),
               options.min_query_budget);
  // Re-evaluates the flags of the faces around the given vertices; returns the new total.
  std::vector<int> face_mark(static_cast<size_t>(source.num_faces()), -1);
  int face_stamp = 0;
  auto refresh = [&](const std::vector<int>& verts) {
    ++face_stamp;
    for (int v : verts)
      sf.each(v, [&](int f) {
        if (face_mark[static_cast<size_t>(f)] == face_stamp) return;
        face_mark[static_cast<size_t>(f)] = face_stamp;
        ++queries;
        Eigen::Vector3d q[3];
        for (int k = 0; k < 3; ++k) q[k] = images[static_cast<size_t>(source.F(f, k))].point;
        const char now = (q[1] - q[0]).cross(q[2] - q[0]).squaredNorm() == 0.0 ||
                         image_triangle_flipped(tree, target_normals, q[0], q[1], q[2],
                                                images[static_cast<size_t>(source.F(f, 0))].face);
        // Zero-area images count here (relocation avoids them) but not in flipped_image_faces.
        flips += now - flags[static_cast<size_t>(f)];
        flags[static_cast<size_t>(f)] = now;
      });
    return flips;
  };
  std::vector<int> mark(static_cast<size_t>(nv), -1);
  std::vector<int> region;
  std::vector<ClosestPoint> best = images;
  int best_flips = flips, stall = 0;
  for (int round = 0; round < options.max_rounds && flips > 0 && queries <= budget; ++round) {
    ++st.rounds;
    const int rings = std::min(options.max_rings, options.rings + round / options.grow_every);
    region.clear();
    for (Eigen::Index f = 0; f < source.F.rows(); ++f) {
      if (!flags[static_cast<size_t>(f)]) continue;
      for (int k = 0; k < 3; ++k) {
        const int v = source.F(f, k);
        if (mark[static_cast<size_t>(v)] != round) {
          mark[static_cast<size_t>(v)] = round;
          region.push_back(v);
        }
      }
    }
    size_t begin = 0;
    for (int r = 0; r < rings; ++r) {
      const size_t end = region.size();
      for (size_t k = begin; k < end; ++k) {
        const int v = region[k];
        for (int e = w.offset[static_cast<size_t>(v)]; e < w.offset[static_cast<size_t>(v) + 1];
             ++e) {
          const int u = w.neighbor[static_cast<size_t>(e)];
          if (mark[static_cast<size_t>(u)] != round) {
            mark[static_cast<size_t>(u)] = round;
            region.push_back(u);
          }
        }
      }
      begin = end;
    }
    std::sort(region.begin(), region.end());
    for (int pass = 0; pass < options.passes; ++pass) {
      for (int v : region) {
        Eigen::Vector3d avg = Eigen::Vector3d::Zero();
        for (int e = w.offset[static_cast<size_t>(v)]; e < w.offset[static_cast<size_t>(v) + 1];
             ++e)
          avg += w.weight[static_cast<size_t>(e)] *
                 images[static_cast<size_t>(w.neighbor[static_cast<size_t>(e)])].point;
        ClosestPoint& img = images[static_cast<size_t>(v)];
        const ClosestPoint cp = tree.closest_point(avg, img.face);
        // Never jump across a thin sheet (both sides of an ear are close to the average).
        if (cp.face < 0 || target_normals.row(cp.face).dot(target_normals.row(img.face)) < 0.0)
          continue;
        img = cp;
      }
    }
    // Smoothing may add flips for a while (it is how relocation gets out of local minima);
    // the best state is kept.
    refresh(region);
    // Relocation of the vertices of the faces still flipped (never adds flips).
    if (flips > 0) {
      std::vector<int> moved;
      st.relocated += relocate(options, source, target, sf, tf, w, flags, tree, target_normals,
                               images, &moved, &queries, budget, target_edge);
      refresh(moved);
    }
    if (flips < best_flips) {
      best_flips = flips;
      best = images;
      stall = 0;
    } else if (++stall >= options.patience) {
      break;
    }
  }
  images = best;
  st.budget_exhausted = queries > budget;
  // Report with the evaluation's convention (zero-area images are not flips there).
  return finish();
}

}  // namespace

UntangleStats untangle_map(const UntangleOptions& options, const Mesh& source, const Mesh& target,
                           const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                           std::vector<ClosestPoint>& images) {
  const std::vector<ClosestPoint> input = images;
  UntangleStats st = untangle_pass(options, source, target, tree, target_normals, images);
  st.passes = 1;
  UntangleOptions again_options = options;
  again_options.chart.attempts = 0;
  const bool repeat =
      st.flipped_after <= options.repeat_max_fraction * static_cast<double>(source.num_faces());
  while (repeat && st.passes < options.repeats && st.flipped_after > 0) {
    const std::vector<ClosestPoint> previous = images;
    const UntangleStats again =
        untangle_pass(again_options, source, target, tree, target_normals, images);
    if (again.flipped_after > st.flipped_after) {
      images = previous;
      break;
    }
    const bool dropped = again.flipped_after < st.flipped_after;
    st.flipped_after = again.flipped_after;
    st.rounds += again.rounds;
    st.relocated += again.relocated;
    st.budget_exhausted = st.budget_exhausted || again.budget_exhausted;
    ++st.passes;
    if (!dropped) break;
  }
  if (st.passes > 1) {
    st.moved_vertices = 0;
    for (size_t i = 0; i < images.size(); ++i)
      if (images[i].face != input[i].face || images[i].point != input[i].point) ++st.moved_vertices;
  }
  return st;
}

}  // namespace xparam
