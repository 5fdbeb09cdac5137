#include "common/untangle_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "common/errors.h"
#include "common/map_orientation.h"
#include "common/mean_value_weights.h"
#include "common/untangle_in_charts.h"
#include "common/vertex_faces.h"

namespace xparam {
namespace {

struct Candidate {
  double dist;  ///< squared distance to the neighbours' mean-value average
  int face;
  Eigen::Vector3d bary, point;
};

// The image a candidate stands for.
ClosestPoint as_image(const Candidate& c) {
  ClosestPoint img;
  img.face = c.face;
  img.bary = c.bary;
  img.point = c.point;
  img.sq_distance = 0.0;
  return img;
}

// The mean-value average of the images of v's neighbours (w: row-normalised weights).
Eigen::Vector3d mean_value_average(const EdgeWeights& w, const std::vector<ClosestPoint>& images,
                                   int v) {
  Eigen::Vector3d avg = Eigen::Vector3d::Zero();
  for (int e = w.offset[static_cast<size_t>(v)]; e < w.offset[static_cast<size_t>(v) + 1]; ++e)
    avg += w.weight[static_cast<size_t>(e)] *
           images[static_cast<size_t>(w.neighbor[static_cast<size_t>(e)])].point;
  return avg;
}

// True if the image of source face f is flipped (the evaluation's test) or has zero area (which
// the evaluation does not count as a flip, but relocation must not create either).
bool bad_image(const Mesh& source, int f, const std::vector<ClosestPoint>& images,
               const AabbTree& tree, const Eigen::MatrixXd& normals) {
  Eigen::Vector3d q[3];
  for (int k = 0; k < 3; ++k) q[k] = images[static_cast<size_t>(source.F(f, k))].point;
  return (q[1] - q[0]).cross(q[2] - q[0]).squaredNorm() == 0.0 ||
         image_triangle_flipped(tree, normals, q[0], q[1], q[2],
                                images[static_cast<size_t>(source.F(f, 0))].face);
}

// Relocation candidates for source vertex v (see the header), nearest to `avg` (the mean-value
// average of its neighbours' images) first, at most `limit`: the closest point to the average,
// the corners and centroids of the target faces within a few rings of v's image (more where
// its image edges are long), and short moves toward the average and the neighbours where they
// are short. seen_mark (#F target, any values) and stamp are scratch.
void relocation_candidates(const UntangleOptions& options, int v, const Eigen::Vector3d& avg,
                           const Mesh& target, const VertexFaces& tf, const EdgeWeights& w,
                           const AabbTree& tree, const std::vector<ClosestPoint>& images,
                           double target_edge, int limit, std::vector<int>& seen_mark, int& stamp,
                           long long* queries, std::vector<Candidate>& cands,
                           bool on_edges = false) {
  const ClosestPoint& img = images[static_cast<size_t>(v)];
  std::vector<int> ring;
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
    reach +=
        (images[static_cast<size_t>(w.neighbor[static_cast<size_t>(e)])].point - img.point).norm();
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
  cands.clear();
  {
    const ClosestPoint cp = tree.closest_point(avg, img.face);
    if (cp.face >= 0) cands.push_back({(cp.point - avg).squaredNorm(), cp.face, cp.bary, cp.point});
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
    // The target's own corners and edge midpoints: on a sharp rim (a thin ear) only image
    // corners on the rim keep the chords on the surface.
    for (int k = 0; on_edges && k < 6; ++k) {
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      if (k < 3) {
        b[k] = 1.0;
      } else {
        b[k - 3] = b[(k - 2) % 3] = 0.5;
      }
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
  if (cands.size() > static_cast<size_t>(limit)) cands.resize(static_cast<size_t>(limit));
}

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
  std::vector<Candidate> cands;
  std::vector<int> seen_mark(static_cast<size_t>(target.num_faces()), -1);
  int accepted = 0, stamp = 0;
  for (int v : verts) {
    if (*queries > budget) break;
    ClosestPoint& img = images[static_cast<size_t>(v)];
    const int now = incident_flips(v, img.point, img.face, source, sf, images, tree, normals,
                                   std::numeric_limits<int>::max(), queries);
    if (now == 0) continue;
    const Eigen::Vector3d avg = mean_value_average(w, images, v);
    // Candidates sorted by distance to the average: the first one with fewer flips than every
    // earlier one wins ties, so evaluation stops as soon as a flip-free candidate is found and
    // counting stops as soon as a candidate cannot beat the best so far.
    relocation_candidates(options, v, avg, target, tf, w, tree, images, target_edge,
                          options.max_candidates, seen_mark, stamp, queries, cands);
    ClosestPoint best = img;
    int best_flips = now;
    for (const Candidate& c : cands) {
      const int fl = incident_flips(v, c.point, c.face, source, sf, images, tree, normals,
                                    best_flips, queries);
      if (fl < best_flips) {
        best_flips = fl;
        best = as_image(c);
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
// flags: if sized #F on entry, flipped_image_faces of `images` (not recomputed); on return,
// those of the result.
// geometry: shared, or null (then built here when needed).
UntangleStats untangle_pass(const UntangleOptions& options, const Mesh& source, const Mesh& target,
                            const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                            std::vector<ClosestPoint>& images, std::vector<char>& flags,
                            const UntangleGeometry* geometry) {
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
  if (flags.size() == static_cast<size_t>(source.num_faces()))
    st.flipped_before = static_cast<int>(std::count(flags.begin(), flags.end(), 1));
  else
    st.flipped_before = count_flipped_images(source.F, images, tree, target_normals, &flags);
  st.flipped_after = st.flipped_before;
  if (st.flipped_before == 0) return st;
  const std::vector<ClosestPoint> input = images;
  // Charts first (they unfold whole tangles at once), the rounds on what they leave, then the
  // charts again on what the rounds leave.
  std::unique_ptr<UntangleGeometry> own;
  auto shared = [&]() -> const UntangleGeometry& {
    if (!geometry) {
      own = std::make_unique<UntangleGeometry>(source, target);
      geometry = own.get();
    }
    return *geometry;
  };
  // (Without attempts the charts only check their options: no geometry needed.)
  st.chart = untangle_in_charts(options.chart, source, target, tree, target_normals, images,
                                options.chart.attempts > 0 ? &shared() : nullptr, &flags);
  // Without attempts the charts leave the images as they are.
  int flips = options.chart.attempts > 0
                  ? count_flipped_images(source.F, images, tree, target_normals, &flags)
                  : st.flipped_before;
  auto finish = [&] {
    if (st.chart.flipped_after > 0 && flips > 0) {
      const ChartUntangleStats again = untangle_in_charts(options.chart, source, target, tree,
                                                          target_normals, images, &shared());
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

  const EdgeWeights& w = shared().weights;
  const VertexFaces &sf = geometry->source_faces, &tf = geometry->target_faces;
  long long queries = 0;
  double target_edge = geometry->target_mean_edge;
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
        const char now = bad_image(source, f, images, tree, target_normals) ? 1 : 0;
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
        const Eigen::Vector3d avg = mean_value_average(w, images, v);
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

JointRelocationStats relocate_corners_jointly(const UntangleOptions& options, const Mesh& source,
                                              const Mesh& target, const AabbTree& tree,
                                              const Eigen::MatrixXd& target_normals,
                                              std::vector<ClosestPoint>& images,
                                              const std::vector<char>* flipped_in,
                                              const UntangleGeometry* geometry) {
  const int nv = source.num_vertices();
  if (static_cast<int>(images.size()) != nv)
    throw AlgorithmError("relocate_corners_jointly: " + std::to_string(images.size()) +
                         " images for " + std::to_string(nv) + " source vertices");
  if (options.joint_candidates < 1 || options.joint_triple_candidates < 0 ||
      options.joint_sweeps < 0 || options.joint_max_faces < 0)
    throw UsageError(
        "relocate_corners_jointly: invalid options (need joint_candidates >= 1, "
        "joint_triple_candidates >= 0, joint_sweeps >= 0, joint_max_faces >= 0)");
  JointRelocationStats st;
  const int nf = source.num_faces();
  // Zero-area images count as bad here (a move must not create one), as in relocate.
  auto bad = [&](int f) {
    ++st.queries;
    return bad_image(source, f, images, tree, target_normals);
  };
  std::vector<char> flags;
  if (flipped_in && flipped_in->size() == static_cast<size_t>(nf))
    flags = *flipped_in;
  else
    count_flipped_images(source.F, images, tree, target_normals, &flags);
  std::vector<int> flipped;
  for (int f = 0; f < nf; ++f)
    if (flags[static_cast<size_t>(f)]) flipped.push_back(f);
  st.flipped_before = static_cast<int>(flipped.size());
  st.flipped_after = st.flipped_before;
  if (flipped.empty() || options.joint_sweeps == 0 || st.flipped_before > options.joint_max_faces)
    return st;
  std::unique_ptr<UntangleGeometry> own;
  if (!geometry) {
    own = std::make_unique<UntangleGeometry>(source, target);
    geometry = own.get();
  } else if (!geometry->fits(source, target)) {
    throw AlgorithmError(
        "relocate_corners_jointly: the shared geometry was built for other meshes");
  }
  const EdgeWeights& w = geometry->weights;
  const VertexFaces &sf = geometry->source_faces, &tf = geometry->target_faces;
  double target_edge = geometry->target_mean_edge;
  if (!(target_edge > 0)) target_edge = 1.0;
  std::vector<int> seen_mark(static_cast<size_t>(target.num_faces()), -1);
  int stamp = 0;
  std::vector<Candidate> cands[3];
  std::vector<int> around;
  for (int sweep = 0; sweep < options.joint_sweeps; ++sweep) {
    bool improved = false;
    for (int f : flipped) {
      const int corner[3] = {source.F(f, 0), source.F(f, 1), source.F(f, 2)};
      around.clear();
      for (int v : corner) sf.each(v, [&](int g) { around.push_back(g); });
      std::sort(around.begin(), around.end());
      around.erase(std::unique(around.begin(), around.end()), around.end());
      // The flipped face first: it is the likeliest to stay bad, and counting stops early.
      std::iter_swap(around.begin(), std::find(around.begin(), around.end(), f));
      // Bad faces among `around`, counting stopped at `limit`.
      auto count = [&](int limit) {
        int n = 0;
        for (int g : around) {
          if (n >= limit) break;
          n += bad(g) ? 1 : 0;
        }
        return n;
      };
      const int now = count(std::numeric_limits<int>::max());
      if (now == 0) continue;
      // The corners and their neighbours may move; `region`: the faces around any of them.
      std::vector<int> free_verts(corner, corner + 3);
      for (int v : corner)
        for (int e = w.offset[static_cast<size_t>(v)]; e < w.offset[static_cast<size_t>(v) + 1];
             ++e)
          free_verts.push_back(w.neighbor[static_cast<size_t>(e)]);
      std::sort(free_verts.begin(), free_verts.end());
      free_verts.erase(std::unique(free_verts.begin(), free_verts.end()), free_verts.end());
      std::vector<int> region;
      for (int v : free_verts) sf.each(v, [&](int g) { region.push_back(g); });
      std::sort(region.begin(), region.end());
      region.erase(std::unique(region.begin(), region.end()), region.end());
      auto region_bad = [&] {
        int n = 0;
        for (int g : region) n += bad(g) ? 1 : 0;
        return n;
      };
      std::vector<ClosestPoint> saved;
      for (int v : free_verts) saved.push_back(images[static_cast<size_t>(v)]);
      const int region_before = region_bad();
      bool fixed = false;
      for (int round = 0; round <= options.joint_plateau_rounds && !fixed; ++round) {
        if (round > 0) {
          // Plateau moves: each free vertex goes to the candidate nearest its average among those
          // that do not add a bad face around it.
          for (int v : free_verts) {
            const Eigen::Vector3d a = mean_value_average(w, images, v);
            std::vector<Candidate> cv;
            relocation_candidates(options, v, a, target, tf, w, tree, images, target_edge,
                                  options.joint_candidates, seen_mark, stamp, &st.queries, cv,
                                  true);
            ClosestPoint& img = images[static_cast<size_t>(v)];
            const int here =
                incident_flips(v, img.point, img.face, source, sf, images, tree, target_normals,
                               std::numeric_limits<int>::max(), &st.queries);
            const double here_cost = (img.point - a).squaredNorm();
            for (const Candidate& c : cv) {
              if (!(c.dist < here_cost)) break;
              if (incident_flips(v, c.point, c.face, source, sf, images, tree, target_normals,
                                 here + 1, &st.queries) <= here) {
                img = as_image(c);
                break;
              }
            }
          }
        }
        const int cur = count(std::numeric_limits<int>::max());
        if (cur == 0) {
          fixed = true;
          break;
        }
        Eigen::Vector3d avg[3];
        for (int c = 0; c < 3; ++c) {
          avg[c] = mean_value_average(w, images, corner[c]);
          relocation_candidates(options, corner[c], avg[c], target, tf, w, tree, images,
                                target_edge, options.joint_candidates, seen_mark, stamp,
                                &st.queries, cands[c], true);
        }
        const ClosestPoint keep[3] = {images[static_cast<size_t>(corner[0])],
                                      images[static_cast<size_t>(corner[1])],
                                      images[static_cast<size_t>(corner[2])]};
        auto place = [&](int c, const Candidate& k) {
          images[static_cast<size_t>(corner[c])] = as_image(k);
        };
        // The best assignment: fewest bad faces, then the least sum of squared distances to the
        // averages; index -1 keeps the corner's image.
        int best = cur, best_idx[3] = {-1, -1, -1};
        double best_cost = std::numeric_limits<double>::infinity();
        auto consider = [&](const int idx[3]) {
          double cost = 0;
          for (int c = 0; c < 3; ++c)
            cost += idx[c] < 0 ? (keep[c].point - avg[c]).squaredNorm()
                               : cands[c][static_cast<size_t>(idx[c])].dist;
          for (int c = 0; c < 3; ++c)
            if (idx[c] >= 0) place(c, cands[c][static_cast<size_t>(idx[c])]);
          // Until something beats the current count, a tie is worthless: stop counting at it.
          const int n = count(best < cur ? best + 1 : best);
          for (int c = 0; c < 3; ++c) images[static_cast<size_t>(corner[c])] = keep[c];
          if (n < best || (n == best && best < cur && cost < best_cost)) {
            best = n;
            best_cost = cost;
            std::copy(idx, idx + 3, best_idx);
          }
        };
        for (int c = 0; c < 3; ++c) {  // pairs (c, c + 1)
          const int d = (c + 1) % 3;
          for (int i = 0; i < static_cast<int>(cands[c].size()); ++i)
            for (int j = 0; j < static_cast<int>(cands[d].size()); ++j) {
              int idx[3] = {-1, -1, -1};
              idx[c] = i;
              idx[d] = j;
              consider(idx);
            }
        }
        const int k3 = options.joint_triple_candidates;
        for (int i = 0; i < std::min(k3, static_cast<int>(cands[0].size())); ++i)
          for (int j = 0; j < std::min(k3, static_cast<int>(cands[1].size())); ++j)
            for (int k = 0; k < std::min(k3, static_cast<int>(cands[2].size())); ++k) {
              const int idx[3] = {i, j, k};
              consider(idx);
            }
        for (int c = 0; c < 3; ++c)
          if (best_idx[c] >= 0) place(c, cands[c][static_cast<size_t>(best_idx[c])]);
        if (best == 0) fixed = true;
      }
      const int region_after = region_bad();
      if (region_after < region_before) {
        for (size_t i = 0; i < free_verts.size(); ++i) {
          const ClosestPoint& o = saved[i];
          const ClosestPoint& c = images[static_cast<size_t>(free_verts[i])];
          if (o.face != c.face || o.point != c.point) ++st.moves;
        }
        improved = true;
      } else {
        for (size_t i = 0; i < free_verts.size(); ++i)
          images[static_cast<size_t>(free_verts[i])] = saved[i];
      }
    }
    // The new list of bad faces (a move may also have cleared faces next to the one it fixed).
    count_flipped_images(source.F, images, tree, target_normals, &flags);
    flipped.clear();
    for (int f = 0; f < nf; ++f)
      if (flags[static_cast<size_t>(f)]) flipped.push_back(f);
    st.flipped_after = static_cast<int>(flipped.size());
    if (!improved || flipped.empty()) break;
  }
  return st;
}

UntangleStats untangle_map(const UntangleOptions& options, const Mesh& source, const Mesh& target,
                           const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                           std::vector<ClosestPoint>& images, std::vector<char>* flipped,
                           const UntangleGeometry* geometry) {
  if (geometry && !geometry->fits(source, target))
    throw AlgorithmError("untangle_map: the shared geometry was built for other meshes");
  const std::vector<ClosestPoint> input = images;
  std::vector<char> flags;
  if (flipped && flipped->size() == static_cast<size_t>(source.num_faces())) flags = *flipped;
  UntangleStats st =
      untangle_pass(options, source, target, tree, target_normals, images, flags, geometry);
  st.passes = 1;
  UntangleOptions again_options = options;
  again_options.chart.attempts = 0;
  const bool repeat =
      st.flipped_after <= options.repeat_max_fraction * static_cast<double>(source.num_faces());
  while (repeat && st.passes < options.repeats && st.flipped_after > 0) {
    const std::vector<ClosestPoint> previous = images;
    const std::vector<char> previous_flags = flags;
    const UntangleStats again =
        untangle_pass(again_options, source, target, tree, target_normals, images, flags, geometry);
    if (again.flipped_after > st.flipped_after) {
      images = previous;
      flags = previous_flags;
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
  if (flipped) flipped->swap(flags);
  return st;
}

}  // namespace xparam
