#include "common/untangle_in_charts.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <utility>

#include "common/disk_embedding.h"
#include "common/errors.h"
#include "common/locate_in_triangulation.h"
#include "common/map_orientation.h"
#include "common/mean_value_weights.h"
#include "common/triangle_frame.h"
#include "common/untangle_planar.h"
#include "common/vertex_faces.h"

namespace xparam {
namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Keeps the part of the convex polygon `poly` left of the line a -> b, at a distance of at least
// mu |b - a| from it.
void clip_left_of(std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& a,
                  const Eigen::Vector2d& b, double mu, std::vector<Eigen::Vector2d>& tmp) {
  const Eigen::Vector2d d = b - a;
  const double len = d.norm();
  if (!(len > 0)) {
    poly.clear();
    return;
  }
  auto side = [&](const Eigen::Vector2d& p) { return cross2(d, p - a) / len - mu * len; };
  tmp.clear();
  const size_t n = poly.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % n];
    const double sp = side(p), sq = side(q);
    if (sp >= 0) tmp.push_back(p);
    if ((sp >= 0) != (sq >= 0)) tmp.push_back(p + (q - p) * (sp / (sp - sq)));
  }
  poly.swap(tmp);
}

// Area centroid of a convex polygon; false if its area is (numerically) zero.
bool polygon_centroid(const std::vector<Eigen::Vector2d>& poly, double scale2, Eigen::Vector2d* c) {
  if (poly.size() < 3) return false;
  double a = 0;
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % poly.size()];
    const double w = cross2(p, q);
    a += w;
    s += w * (p + q);
  }
  if (!(a > 1e-14 * scale2)) return false;
  *c = s / (3.0 * a);
  return true;
}

// The point of the convex polygon `poly` (counter-clockwise) nearest p.
Eigen::Vector2d closest_in_polygon(const std::vector<Eigen::Vector2d>& poly,
                                   const Eigen::Vector2d& p) {
  bool inside = true;
  for (size_t i = 0; i < poly.size() && inside; ++i)
    inside = cross2(poly[(i + 1) % poly.size()] - poly[i], p - poly[i]) >= 0;
  if (inside) return p;
  Eigen::Vector2d best = poly[0];
  double best_d = (p - best).squaredNorm();
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i], d = poly[(i + 1) % poly.size()] - a;
    const double len2 = d.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d q = a + t * d;
    if ((p - q).squaredNorm() < best_d) {
      best_d = (p - q).squaredNorm();
      best = q;
    }
  }
  return best;
}

class ChartUntangler {
 public:
  ChartUntangler(const ChartUntangleOptions& options, const Mesh& source, const Mesh& target,
                 const AabbTree& tree, const Eigen::MatrixXd& normals,
                 std::vector<ClosestPoint>& images, const UntangleGeometry& geometry,
                 const std::vector<char>* flipped)
      : opt_(options),
        S_(source),
        T_(target),
        tree_(tree),
        N_(normals),
        img_(images),
        sf_(geometry.source_faces),
        tf_(geometry.target_faces),
        tadj_(geometry.target_adjacency),
        w_(geometry.weights),
        vmark_(static_cast<size_t>(source.num_vertices()), 0),
        slot_(static_cast<size_t>(source.num_vertices()), -1),
        fmark_(static_cast<size_t>(target.num_faces()), 0),
        local_face_(static_cast<size_t>(target.num_faces()), -1),
        tvert_(static_cast<size_t>(target.num_vertices()), -1),
        smark_(static_cast<size_t>(source.num_faces()), 0) {
    budget_ = static_cast<long long>(options.work_budget) *
              std::max(source.num_vertices(), target.num_vertices());
    target_edge_ = geometry.target_mean_edge;
    // bad(f) for every face: the flip flags (given, or on all cores), plus the zero-area images.
    if (flipped && flipped->size() == static_cast<size_t>(source.num_faces()))
      flags_ = *flipped;
    else
      count_flipped_images(source.F, images, tree, normals, &flags_);
    for (int f = 0; f < source.num_faces(); ++f) {
      const Eigen::Vector3d& a = img_[static_cast<size_t>(S_.F(f, 0))].point;
      const Eigen::Vector3d& b = img_[static_cast<size_t>(S_.F(f, 1))].point;
      const Eigen::Vector3d& c = img_[static_cast<size_t>(S_.F(f, 2))].point;
      if ((b - a).cross(c - a).squaredNorm() == 0.0) flags_[static_cast<size_t>(f)] = 1;
    }
  }

  long long work() const { return work_; }
  int optimised() const { return optimised_; }
  int optimised_untangled() const { return optimised_ok_; }
  int flips() const { return static_cast<int>(std::count(flags_.begin(), flags_.end(), 1)); }

  void run(ChartUntangleStats* st) {
    const int nv = S_.num_vertices();
    std::vector<int> free_mark(static_cast<size_t>(nv), -1), frontier, cluster, queue;
    for (int attempt = 0; attempt < opt_.attempts; ++attempt) {
      // Free vertices: those of the flipped faces, grown by the attempt's rings.
      std::vector<int> seeds;
      for (int f = 0; f < S_.num_faces(); ++f)
        if (flags_[static_cast<size_t>(f)])
          for (int k = 0; k < 3; ++k) {
            const int v = S_.F(f, k);
            if (free_mark[static_cast<size_t>(v)] != attempt) {
              free_mark[static_cast<size_t>(v)] = attempt;
              seeds.push_back(v);
            }
          }
      if (seeds.empty()) break;
      frontier = seeds;
      const int rings = opt_.rings + attempt * opt_.ring_step;
      for (int r = 0; r < rings; ++r) {
        std::vector<int> next;
        append_unmarked_neighbours(frontier, 0, frontier.size(), free_mark, attempt, &next);
        frontier.swap(next);
      }
      // Clusters: connected components of the free vertices, in ascending order of their
      // smallest vertex id (deterministic).
      std::vector<char> done(static_cast<size_t>(nv), 0);
      for (int s = 0; s < nv; ++s) {
        if (free_mark[static_cast<size_t>(s)] != attempt || done[static_cast<size_t>(s)]) continue;
        cluster.clear();
        queue.assign(1, s);
        done[static_cast<size_t>(s)] = 1;
        for (size_t q = 0; q < queue.size(); ++q) {
          const int v = queue[q];
          cluster.push_back(v);
          for (int e = w_.offset[static_cast<size_t>(v)]; e < w_.offset[static_cast<size_t>(v) + 1];
               ++e) {
            const int u = w_.neighbor[static_cast<size_t>(e)];
            if (free_mark[static_cast<size_t>(u)] == attempt && !done[static_cast<size_t>(u)]) {
              done[static_cast<size_t>(u)] = 1;
              queue.push_back(u);
            }
          }
        }
        if (static_cast<int>(cluster.size()) > opt_.max_cluster_vertices) continue;
        if (work_ > budget_) {
          st->budget_exhausted = true;
          return;
        }
        std::sort(cluster.begin(), cluster.end());
        // Clusters without a flipped face (a flipped neighbour was fixed by an earlier one).
        bool any = false;
        for (int v : cluster)
          sf_.each(v, [&](int f) { any = any || flags_[static_cast<size_t>(f)]; });
        if (!any) continue;
        ++st->clusters;
        const int result = untangle_cluster(cluster);

        if (result > 0) ++st->accepted;
        if (result == -1) ++st->skipped_not_disk;
        if (result == -2) ++st->stuck_in_chart;
        if (result == -3) ++st->worse_in_3d;
        if (result == -4) ++st->moved_too_far;
      }
    }
  }

 private:
  // Flipped or zero-area image of source face f.
  bool bad(int f) const {
    const Eigen::Vector3d& a = img_[static_cast<size_t>(S_.F(f, 0))].point;
    const Eigen::Vector3d& b = img_[static_cast<size_t>(S_.F(f, 1))].point;
    const Eigen::Vector3d& c = img_[static_cast<size_t>(S_.F(f, 2))].point;
    if ((b - a).cross(c - a).squaredNorm() == 0.0) return true;
    return image_triangle_flipped(tree_, N_, a, b, c, img_[static_cast<size_t>(S_.F(f, 0))].face);
  }

  // Adds the target faces within one ring (through shared vertices) of region_.
  void grow_region() {
    const size_t end = region_.size();
    for (size_t i = 0; i < end; ++i)
      for (int k = 0; k < 3; ++k)
        tf_.each(T_.F(region_[i], k), [&](int g) {
          if (fmark_[static_cast<size_t>(g)] != fstamp_) {
            fmark_[static_cast<size_t>(g)] = fstamp_;
            region_.push_back(g);
          }
        });
  }

  bool region_connected() {
    if (region_.empty()) return false;
    ++cstamp_;
    if (cmark_.size() != fmark_.size()) cmark_.assign(fmark_.size(), 0);
    std::vector<int> q(1, region_[0]);
    cmark_[static_cast<size_t>(region_[0])] = cstamp_;
    for (size_t i = 0; i < q.size(); ++i)
      for (int h : tadj_[static_cast<size_t>(q[i])])
        if (h >= 0 && fmark_[static_cast<size_t>(h)] == fstamp_ &&
            cmark_[static_cast<size_t>(h)] != cstamp_) {
          cmark_[static_cast<size_t>(h)] = cstamp_;
          q.push_back(h);
        }
    return q.size() == region_.size();
  }

  // Adds every component of the region's complement that is smaller than the region.
  void fill_holes() {
    ++cstamp_;
    const int outside = ++cstamp_;  // complement faces known to be in a large component
    const int probe = cstamp_ - 1;  // faces visited by the current probe
    if (cmark_.size() != fmark_.size()) cmark_.assign(fmark_.size(), 0);
    const size_t cap = region_.size();
    const size_t end = region_.size();
    std::vector<int> comp;
    for (size_t i = 0; i < end; ++i)
      for (int h0 : tadj_[static_cast<size_t>(region_[i])]) {
        if (h0 < 0 || fmark_[static_cast<size_t>(h0)] == fstamp_ ||
            cmark_[static_cast<size_t>(h0)] == outside || cmark_[static_cast<size_t>(h0)] == probe)
          continue;
        comp.assign(1, h0);
        cmark_[static_cast<size_t>(h0)] = probe;
        bool large = false;
        for (size_t q = 0; q < comp.size() && !large; ++q)
          for (int h : tadj_[static_cast<size_t>(comp[q])]) {
            if (h < 0 || fmark_[static_cast<size_t>(h)] == fstamp_) continue;
            if (cmark_[static_cast<size_t>(h)] == outside) {
              large = true;
              break;
            }
            if (cmark_[static_cast<size_t>(h)] == probe) continue;
            cmark_[static_cast<size_t>(h)] = probe;
            comp.push_back(h);
            if (comp.size() > cap) {
              large = true;
              break;
            }
          }
        if (large) {
          for (int h : comp) cmark_[static_cast<size_t>(h)] = outside;
        } else {
          for (int h : comp) {
            fmark_[static_cast<size_t>(h)] = fstamp_;
            region_.push_back(h);
          }
        }
      }
  }

  // Builds the local mesh of region_ and its boundary loop; false if it is not a disk.
  bool build_chart(Mesh* local, std::vector<int>* loop, std::vector<int>* global_vertex) {
    global_vertex->clear();
    const int nf = static_cast<int>(region_.size());
    local->F.resize(nf, 3);
    for (int i = 0; i < nf; ++i) {
      const int g = region_[static_cast<size_t>(i)];
      local_face_[static_cast<size_t>(g)] = i;
      for (int k = 0; k < 3; ++k) {
        const int u = T_.F(g, k);
        if (tvert_[static_cast<size_t>(u)] < 0) {
          tvert_[static_cast<size_t>(u)] = static_cast<int>(global_vertex->size());
          global_vertex->push_back(u);
        }
        local->F(i, k) = tvert_[static_cast<size_t>(u)];
      }
    }
    const int n = static_cast<int>(global_vertex->size());
    local->V.resize(n, 3);
    for (int i = 0; i < n; ++i)
      local->V.row(i) = T_.V.row((*global_vertex)[static_cast<size_t>(i)]);
    // Boundary half-edges: edges whose other face is not in the region.
    std::vector<int> next(static_cast<size_t>(n), -1);
    int boundary_edges = 0, interior_halfedges = 0;
    bool ok = true;
    for (int i = 0; i < nf && ok; ++i) {
      const int g = region_[static_cast<size_t>(i)];
      for (int k = 0; k < 3; ++k) {
        const int h = tadj_[static_cast<size_t>(g)][static_cast<size_t>(k)];
        if (h >= 0 && fmark_[static_cast<size_t>(h)] == fstamp_) {
          ++interior_halfedges;
          continue;
        }
        const int a = local->F(i, k), b = local->F(i, (k + 1) % 3);
        if (next[static_cast<size_t>(a)] >= 0) {
          ok = false;  // two boundary edges leave a: a pinched region
          break;
        }
        next[static_cast<size_t>(a)] = b;
        ++boundary_edges;
      }
    }
    if (ok && boundary_edges >= 3) {
      const int edges = boundary_edges + interior_halfedges / 2;
      ok = n - edges + nf == 1;
    } else {
      ok = false;
    }
    if (ok) {
      loop->clear();
      int start = -1;
      for (int i = 0; i < n && start < 0; ++i)
        if (next[static_cast<size_t>(i)] >= 0) start = i;
      int v = start;
      do {
        loop->push_back(v);
        v = next[static_cast<size_t>(v)];
      } while (v >= 0 && v != start && static_cast<int>(loop->size()) <= boundary_edges);
      ok = v == start && static_cast<int>(loop->size()) == boundary_edges;
    }
    return ok;
  }

  void release_chart(const std::vector<int>& global_vertex) {
    for (int g : region_) local_face_[static_cast<size_t>(g)] = -1;
    for (int u : global_vertex) tvert_[static_cast<size_t>(u)] = -1;
  }

  // Untangles one cluster of free source vertices. Returns 1 if its new images were kept; 0 if
  // the chart failed, -1 if its target region is not a disk, -2 if the chart triangulation
  // stayed tangled, -3 if the result had no fewer flips on the surface, -4 if it moved a vertex
  // further than ChartUntangleOptions::max_move.
  int untangle_cluster(const std::vector<int>& cluster) {
    const int num_free = set_free(cluster);
    const int result = untangle_cluster_impl(num_free);
    clear_free();
    return result;
  }

  // Appends to *out every neighbour (source one-ring) of the vertices from[begin, end) whose mark
  // is not `stamp` and that `accept` takes, marking it.
  template <class Accept>
  void append_unmarked_neighbours(const std::vector<int>& from, size_t begin, size_t end,
                                  std::vector<int>& marks, int stamp, std::vector<int>* out,
                                  Accept accept) const {
    for (size_t i = begin; i < end; ++i) {
      const int v = from[i];
      for (int e = w_.offset[static_cast<size_t>(v)]; e < w_.offset[static_cast<size_t>(v) + 1];
           ++e) {
        const int u = w_.neighbor[static_cast<size_t>(e)];
        if (marks[static_cast<size_t>(u)] != stamp && accept(u)) {
          marks[static_cast<size_t>(u)] = stamp;
          out->push_back(u);
        }
      }
    }
  }
  void append_unmarked_neighbours(const std::vector<int>& from, size_t begin, size_t end,
                                  std::vector<int>& marks, int stamp, std::vector<int>* out) const {
    append_unmarked_neighbours(from, begin, end, marks, stamp, out, [](int) { return true; });
  }

  // all_ = the free vertices, then their fixed ring; slot_ indexes it; faces_ = the source
  // faces around the free vertices. Returns the number of free vertices.
  int set_free(const std::vector<int>& free_vertices) {
    ++vstamp_;
    for (int v : free_vertices) vmark_[static_cast<size_t>(v)] = vstamp_;
    all_ = free_vertices;
    append_unmarked_neighbours(free_vertices, 0, free_vertices.size(), vmark_, vstamp_, &all_);
    for (size_t i = 0; i < all_.size(); ++i)
      slot_[static_cast<size_t>(all_[i])] = static_cast<int>(i);
    ++sstamp_;
    faces_.clear();
    for (int v : free_vertices)
      sf_.each(v, [&](int f) {
        if (smark_[static_cast<size_t>(f)] != sstamp_) {
          smark_[static_cast<size_t>(f)] = sstamp_;
          faces_.push_back(f);
        }
      });
    std::sort(faces_.begin(), faces_.end());
    return static_cast<int>(free_vertices.size());
  }

  void clear_free() {
    for (int v : all_) slot_[static_cast<size_t>(v)] = -1;
  }

  // Whether every neighbour of v is in the domain of the last extend_free_in_chart.
  bool ring_in_domain(int v) const {
    for (int e = w_.offset[static_cast<size_t>(v)]; e < w_.offset[static_cast<size_t>(v) + 1]; ++e)
      if (dmark_[static_cast<size_t>(w_.neighbor[static_cast<size_t>(e)])] != dstamp_) return false;
    return true;
  }

  // Frees the vertices in `added` (and one ring around them, within the domain) in addition to
  // the current free vertices; chart positions restart from the images. Returns the new count.
  int add_free(int num_free, std::vector<int> added, const Eigen::MatrixXd& uv, const Mesh& local) {
    std::vector<int> free_vertices(all_.begin(), all_.begin() + num_free);
    ++vstamp_;
    for (int v : free_vertices) vmark_[static_cast<size_t>(v)] = vstamp_;
    std::vector<int> grown;
    for (int v : added)
      if (vmark_[static_cast<size_t>(v)] != vstamp_ && ring_in_domain(v)) {
        vmark_[static_cast<size_t>(v)] = vstamp_;
        grown.push_back(v);
      }
    if (grown.empty()) return num_free;
    append_unmarked_neighbours(grown, 0, grown.size(), vmark_, vstamp_, &grown,
                               [&](int u) { return ring_in_domain(u); });
    free_vertices.insert(free_vertices.end(), grown.begin(), grown.end());
    std::sort(free_vertices.begin(), free_vertices.end());
    clear_free();
    const int n = set_free(free_vertices);
    P_.resize(all_.size());
    for (size_t i = 0; i < all_.size(); ++i) P_[i] = chart_position(all_[i], uv, local);
    return n;
  }

  // Chart position of vertex v's image (its face must be in the chart).
  Eigen::Vector2d chart_position(int v, const Eigen::MatrixXd& uv, const Mesh& local) const {
    const ClosestPoint& c = img_[static_cast<size_t>(v)];
    const int lf = local_face_[static_cast<size_t>(c.face)];
    Eigen::Vector2d p = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) p += c.bary[k] * uv.row(local.F(lf, k)).transpose();
    return p;
  }

  // The tangle in the chart can reach beyond the faces flipped on the surface (the surface test
  // and the chart disagree on sheared, nearly flat triangles): frees, in addition, the vertices
  // of every source triangle inverted in the chart among those whose images lie in it (and
  // whose vertices' one-rings do too), plus one ring. Returns the new number of free vertices.
  int extend_free_in_chart(int num_free, const Eigen::MatrixXd& uv, const Mesh& local) {
    const int nv = S_.num_vertices();
    if (dmark_.empty()) dmark_.assign(static_cast<size_t>(nv), 0);
    ++dstamp_;
    auto in_chart = [&](int u) {
      const int g = img_[static_cast<size_t>(u)].face;
      return g >= 0 && local_face_[static_cast<size_t>(g)] >= 0;
    };
    // The domain: source vertices reachable from the cluster through vertices imaged in the
    // chart, bounded.
    std::vector<int> domain;
    for (int v : all_)
      if (in_chart(v)) {
        dmark_[static_cast<size_t>(v)] = dstamp_;
        domain.push_back(v);
      }
    const size_t cap = 4 * all_.size() + 256;
    for (size_t q = 0; q < domain.size() && domain.size() < cap; ++q)
      append_unmarked_neighbours(domain, q, q + 1, dmark_, dstamp_, &domain, in_chart);
    std::vector<int> added;
    ++sstamp_;
    for (int v : domain)
      sf_.each(v, [&](int f) {
        if (smark_[static_cast<size_t>(f)] == sstamp_) return;
        smark_[static_cast<size_t>(f)] = sstamp_;
        Eigen::Vector2d p[3];
        for (int k = 0; k < 3; ++k) {
          const int u = S_.F(f, k);
          if (dmark_[static_cast<size_t>(u)] != dstamp_) return;
          p[k] = chart_position(u, uv, local);
        }
        const double l2 = std::max({(p[1] - p[0]).squaredNorm(), (p[2] - p[1]).squaredNorm(),
                                    (p[0] - p[2]).squaredNorm()});
        if (cross2(p[1] - p[0], p[2] - p[0]) > 1e-12 * l2) return;
        for (int k = 0; k < 3; ++k) added.push_back(S_.F(f, k));
      });
    return add_free(num_free, added, uv, local);
  }

  int untangle_cluster_impl(int num_free) {
    // Target region under the images.
    ++fstamp_;
    region_.clear();
    for (int v : all_) {
      const int g = img_[static_cast<size_t>(v)].face;
      if (g < 0) return 0;
      if (fmark_[static_cast<size_t>(g)] != fstamp_) {
        fmark_[static_cast<size_t>(g)] = fstamp_;
        region_.push_back(g);
      }
    }
    for (int r = 0; r < opt_.target_rings; ++r) grow_region();
    Mesh local;
    std::vector<int> loop, global_vertex;
    bool disk = false;
    for (int tries = 0; tries < 4 && !disk; ++tries) {
      if (tries > 0) grow_region();
      if (!region_connected()) continue;
      fill_holes();
      disk = build_chart(&local, &loop, &global_vertex);
      if (!disk) release_chart(global_vertex);
    }
    if (!disk) return -1;
    const int result = untangle_in_chart(local, loop, num_free);
    release_chart(global_vertex);
    return result;
  }

  int untangle_in_chart(const Mesh& local, const std::vector<int>& loop, int num_free) {
    const int n = local.num_vertices();
    // Flatten the region onto the unit disk.
    Eigen::MatrixXd loop_points(static_cast<Eigen::Index>(loop.size()), 3);
    for (size_t i = 0; i < loop.size(); ++i)
      loop_points.row(static_cast<Eigen::Index>(i)) = local.V.row(loop[i]);
    Eigen::MatrixXd uv = Eigen::MatrixXd::Zero(n, 2);
    try {
      const Eigen::MatrixXd circle = circle_by_arc_length(loop_points, {{0, 0.0}});
      for (size_t i = 0; i < loop.size(); ++i)
        uv.row(loop[i]) = circle.row(static_cast<Eigen::Index>(i));
      if (n > static_cast<int>(loop.size())) {
        EdgeWeights tw = mean_value_weights(local.V, local.F);
        normalize_rows(tw);
        DiskSolverOptions so;
        so.kind = DiskSolverKind::kSparseLU;
        DiskSolver solver(tw, loop, so);
        solver.solve(tw, uv);
      }
    } catch (const AlgorithmError&) {
      return 0;
    }
    if (count_flips(uv, local.F).total() > 0) return 0;
    for (size_t i = 0; i < all_.size(); ++i)
      if (local_face_[static_cast<size_t>(img_[static_cast<size_t>(all_[i])].face)] < 0) return 0;
    P_.resize(all_.size());
    for (size_t i = 0; i < all_.size(); ++i) P_[i] = chart_position(all_[i], uv, local);
    num_free = extend_free_in_chart(num_free, uv, local);
    // Untangle; where the fixed ring blocks it (a notch in the ring leaves a free vertex no
    // kernel), free the fixed corners of the triangles still inverted and start again.
    for (int grow = 0;; ++grow) {
      if (kernel_untangle(num_free) || (tutte(num_free) && kernel_untangle(num_free)) ||
          optimise(num_free))
        break;
      if (grow == opt_.growth_steps) return -2;
      std::vector<int> added;
      for (int f : faces_)
        if (inverted(f))
          for (int k = 0; k < 3; ++k)
            if (slot_[static_cast<size_t>(S_.F(f, k))] >= num_free) added.push_back(S_.F(f, k));
      const int grown = add_free(num_free, added, uv, local);
      if (grown == num_free) return -2;
      num_free = grown;
    }
    // Back to the target surface.
    TriangleLocator locator(uv, local.F, true);
    std::vector<ClosestPoint> old(static_cast<size_t>(num_free));
    for (int i = 0; i < num_free; ++i) {
      ClosestPoint& c = img_[static_cast<size_t>(all_[static_cast<size_t>(i)])];
      old[static_cast<size_t>(i)] = c;
      if (P_[static_cast<size_t>(i)] == chart_position(all_[static_cast<size_t>(i)], uv, local))
        continue;
      c = to_surface(locator, P_[static_cast<size_t>(i)], local_face_[static_cast<size_t>(c.face)]);
    }
    relocate_in_chart(num_free, locator);
    int before = 0, after = 0;
    std::vector<char> now(faces_.size());
    for (size_t i = 0; i < faces_.size(); ++i) {
      before += flags_[static_cast<size_t>(faces_[i])];
      now[i] = bad(faces_[i]);
      after += now[i];
    }
    double moved = 0;
    for (int i = 0; i < num_free; ++i)
      moved = std::max(moved, (img_[static_cast<size_t>(all_[static_cast<size_t>(i)])].point -
                               old[static_cast<size_t>(i)].point)
                                  .norm());
    const bool too_far = moved > opt_.max_move * target_edge_;
    if (after >= before || too_far) {
      for (int i = 0; i < num_free; ++i)
        img_[static_cast<size_t>(all_[static_cast<size_t>(i)])] = old[static_cast<size_t>(i)];
      return too_far && after < before ? -4 : -3;
    }
    for (size_t i = 0; i < faces_.size(); ++i) flags_[static_cast<size_t>(faces_[i])] = now[i];
    return 1;
  }

  // Chart position slots of face f's corners, rotated so that slot v comes first.
  std::array<int, 3> corners(int f, int first) const {
    std::array<int, 3> c{slot_[static_cast<size_t>(S_.F(f, 0))],
                         slot_[static_cast<size_t>(S_.F(f, 1))],
                         slot_[static_cast<size_t>(S_.F(f, 2))]};
    while (c[0] != first) std::rotate(c.begin(), c.begin() + 1, c.end());
    return c;
  }

  bool inverted(int f) const {
    const Eigen::Vector2d& a = P_[static_cast<size_t>(slot_[static_cast<size_t>(S_.F(f, 0))])];
    const Eigen::Vector2d& b = P_[static_cast<size_t>(slot_[static_cast<size_t>(S_.F(f, 1))])];
    const Eigen::Vector2d& c = P_[static_cast<size_t>(slot_[static_cast<size_t>(S_.F(f, 2))])];
    const double l2 =
        std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    return !(cross2(b - a, c - a) > 1e-12 * l2);
  }

  // Mean-value average of source vertex v's neighbours' chart positions (all in slot_).
  Eigen::Vector2d neighbour_average(int v) const {
    Eigen::Vector2d avg = Eigen::Vector2d::Zero();
    for (int e = w_.offset[static_cast<size_t>(v)]; e < w_.offset[static_cast<size_t>(v) + 1]; ++e)
      avg +=
          w_.weight[static_cast<size_t>(e)] *
          P_[static_cast<size_t>(slot_[static_cast<size_t>(w_.neighbor[static_cast<size_t>(e)])])];
    return avg;
  }

  // Gauss-Seidel kernel projection of the free vertices of inverted triangles. True when no
  // triangle of the cluster is inverted.
  bool kernel_untangle(int num_free) {
    std::vector<Eigen::Vector2d> poly;
    // Vertices of inverted triangles, found once per pass.
    std::vector<int> todo;
    int best = -1, stall = 0;
    for (int pass = 0; pass <= opt_.kernel_passes; ++pass) {
      todo.clear();
      int inverted_faces = 0;
      for (int f : faces_)
        if (inverted(f)) {
          ++inverted_faces;
          for (int k = 0; k < 3; ++k) {
            const int sl = slot_[static_cast<size_t>(S_.F(f, k))];
            if (sl < num_free) todo.push_back(sl);
          }
        }
      if (inverted_faces == 0) return true;
      if (pass == opt_.kernel_passes) break;
      // Stop when three passes in a row did not lower the count (a ring with no kernel).
      if (best < 0 || inverted_faces < best) {
        best = inverted_faces;
        stall = 0;
      } else if (++stall >= 3) {
        break;
      }
      std::sort(todo.begin(), todo.end());
      todo.erase(std::unique(todo.begin(), todo.end()), todo.end());
      for (int i : todo) {
        const int v = all_[static_cast<size_t>(i)];
        bool bad_ring = false;
        sf_.each(v, [&](int f) { bad_ring = bad_ring || inverted(f); });
        if (!bad_ring) continue;
        const Eigen::Vector2d avg = neighbour_average(v);
        for (double mu : {opt_.margin, 0.1 * opt_.margin, 0.0}) {
          bool avg_inside = false;
          if (!kernel_of(i, mu, &poly, avg, &avg_inside)) continue;
          // The neighbours' average when it untangles the ring, else the least move that does:
          // the kernel's point nearest the current one.
          P_[static_cast<size_t>(i)] =
              avg_inside ? avg : closest_in_polygon(poly, P_[static_cast<size_t>(i)]);
          break;
        }
      }
    }
    return false;
  }

  // Free vertices as mean-value averages of their neighbours, the fixed ring held: a Tutte
  // embedding of the cluster inside its ring, with the mean-value weights of the current chart
  // positions (positive even across inverted triangles). Where the cluster is not tangled they
  // reproduce its positions (linear precision), so the solve moves vertices only as far as the
  // tangle requires, and Gauss-Seidel from the current positions converges quickly.
  bool tutte(int num_free) {
    const int n = static_cast<int>(all_.size());
    Eigen::MatrixXi F(static_cast<Eigen::Index>(faces_.size()), 3);
    for (size_t i = 0; i < faces_.size(); ++i)
      for (int k = 0; k < 3; ++k)
        F(static_cast<Eigen::Index>(i), k) = slot_[static_cast<size_t>(S_.F(faces_[i], k))];
    Eigen::MatrixXd cur(n, 2);
    for (int i = 0; i < n; ++i) cur.row(i) = P_[static_cast<size_t>(i)].transpose();
    EdgeWeights lw = mean_value_weights(cur, F);
    try {
      normalize_rows(lw);
    } catch (const AlgorithmError&) {
      return false;
    }
    double scale = 0;
    for (int i = 0; i < n; ++i) scale = std::max(scale, P_[static_cast<size_t>(i)].squaredNorm());
    const double tol = 1e-20 * std::max(scale, 1e-30);
    for (int sweep = 0; sweep < opt_.tutte_sweeps; ++sweep) {
      work_ += num_free / 8 + 1;  // a sweep step is much cheaper than a kernel
      double change = 0;
      for (int i = 0; i < num_free; ++i) {
        Eigen::Vector2d avg = Eigen::Vector2d::Zero();
        for (int e = lw.offset[static_cast<size_t>(i)]; e < lw.offset[static_cast<size_t>(i) + 1];
             ++e)
          avg += lw.weight[static_cast<size_t>(e)] *
                 P_[static_cast<size_t>(lw.neighbor[static_cast<size_t>(e)])];
        change = std::max(change, (avg - P_[static_cast<size_t>(i)]).squaredNorm());
        P_[static_cast<size_t>(i)] = avg;
      }
      if (change < tol) break;
    }
    return true;
  }

  // Where kernel projection and Tutte leave the cluster tangled (a non-convex fixed ring, a
  // tangle deeper than one ring): minimise a foldover-free distortion energy of the chart
  // triangles against the source triangles' shapes (untangle_planar). True when no triangle of
  // the cluster is inverted afterwards.
  bool optimise(int num_free) {
    if (!opt_.optimise || num_free == 0) return false;
    // References: the current chart shape of every triangle that is not inverted (the
    // optimisation then moves only what the tangle requires), the source triangle's shape,
    // scaled by the mean chart/source area ratio of the others, for the inverted ones.
    std::vector<std::array<int, 3>> tris(faces_.size());
    std::vector<Eigen::Matrix2d> ref(faces_.size());
    std::vector<char> inv(faces_.size());
    double ratio_sum = 0;
    int ratio_count = 0;
    for (size_t i = 0; i < faces_.size(); ++i) {
      const int f = faces_[i];
      for (int k = 0; k < 3; ++k)
        tris[i][static_cast<size_t>(k)] = slot_[static_cast<size_t>(S_.F(f, k))];
      const Eigen::Matrix2d src =
          triangle_frame(S_.V.row(S_.F(f, 0)).transpose(), S_.V.row(S_.F(f, 1)).transpose(),
                         S_.V.row(S_.F(f, 2)).transpose());
      if (!(src.determinant() > 0)) return false;  // a degenerate source triangle
      inv[i] = inverted(f);
      Eigen::Matrix2d cur;
      cur.col(0) = P_[static_cast<size_t>(tris[i][1])] - P_[static_cast<size_t>(tris[i][0])];
      cur.col(1) = P_[static_cast<size_t>(tris[i][2])] - P_[static_cast<size_t>(tris[i][0])];
      if (!inv[i]) {
        ref[i] = cur;
        ratio_sum += cur.determinant() / src.determinant();
        ++ratio_count;
      } else {
        ref[i] = src;
      }
    }
    int num_inverted = 0;
    for (char c : inv) num_inverted += c;
    // Large tangles (a limb folded over) are rarely untangled this way, at a high cost.
    if (num_inverted > opt_.optimise_max_inverted) return false;
    const double scale = ratio_count > 0 ? std::sqrt(ratio_sum / ratio_count) : 1.0;
    for (size_t i = 0; i < faces_.size(); ++i)
      if (inv[i]) ref[i] *= scale;
    PlanarUntangleOptions po;
    // The chart budget counts kernel computations; 100 triangle evaluations count as one.
    const long long optimise_budget = static_cast<long long>(opt_.optimise_budget) *
                                      std::max(S_.num_vertices(), T_.num_vertices());
    po.max_evaluations = std::max<long long>(
        0, std::min(100 * (budget_ - work_), optimise_budget - optimise_evaluations_));
    if (po.max_evaluations == 0) return false;
    std::vector<Eigen::Vector2d> P = P_;
    const PlanarUntangleResult r = untangle_planar(po, tris, ref, num_free, P);
    work_ += r.evaluations / 100 + 1;
    optimise_evaluations_ += r.evaluations;
    ++optimised_;
    if (!r.untangled) return false;
    P_ = P;
    for (int f : faces_)
      if (inverted(f)) return false;
    ++optimised_ok_;
    return true;
  }

  // Kernel of free slot i's one-ring in the chart, shrunk by mu; false if empty. Also tells
  // whether `avg` lies in it.
  bool kernel_of(int i, double mu, std::vector<Eigen::Vector2d>* poly, const Eigen::Vector2d& avg,
                 bool* avg_inside) {
    ++work_;
    const int v = all_[static_cast<size_t>(i)];
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
    for (int e = w_.offset[static_cast<size_t>(v)]; e < w_.offset[static_cast<size_t>(v) + 1];
         ++e) {
      const Eigen::Vector2d& q =
          P_[static_cast<size_t>(slot_[static_cast<size_t>(w_.neighbor[static_cast<size_t>(e)])])];
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    const Eigen::Vector2d mid = 0.5 * (lo + hi), half = (hi - lo).cwiseMax(1e-12);
    *poly = {mid + Eigen::Vector2d(-half.x(), -half.y()),
             mid + Eigen::Vector2d(half.x(), -half.y()), mid + Eigen::Vector2d(half.x(), half.y()),
             mid + Eigen::Vector2d(-half.x(), half.y())};
    *avg_inside = true;
    sf_.each(v, [&](int f) {
      if (poly->size() < 3) return;
      const std::array<int, 3> c = corners(f, i);
      const Eigen::Vector2d& a = P_[static_cast<size_t>(c[1])];
      const Eigen::Vector2d& b = P_[static_cast<size_t>(c[2])];
      clip_left_of(*poly, a, b, mu, tmp_);
      const Eigen::Vector2d d = b - a;
      const double len = d.norm();
      if (!(len > 0) || cross2(d, avg - a) / len - mu * len < 0) *avg_inside = false;
    });
    Eigen::Vector2d c;
    return polygon_centroid(*poly, half.squaredNorm(), &c);
  }

  // The surface point of chart position p (walk from `hint`, a local face).
  ClosestPoint to_surface(TriangleLocator& locator, const Eigen::Vector2d& p, int hint) const {
    const PointLocation pl = locator.locate(p, hint);
    const int g = region_[static_cast<size_t>(pl.face)];
    ClosestPoint c;
    c.face = g;
    c.bary = pl.bary;
    c.point = pl.bary[0] * T_.V.row(T_.F(g, 0)).transpose() +
              pl.bary[1] * T_.V.row(T_.F(g, 1)).transpose() +
              pl.bary[2] * T_.V.row(T_.F(g, 2)).transpose();
    return c;
  }

  // Flipped or zero-area image triangles around source vertex v (3D test, current images).
  int bad_around(int v) const {
    int n = 0;
    sf_.each(v, [&](int f) { n += bad(f); });
    return n;
  }

  // Chart-valid, surface-aware relocation: every free vertex of a face whose image is flipped on
  // the surface (though not in the chart) tries points of its shrunken kernel (the centroid,
  // the kernel's corners pulled halfway to it, the neighbours' mean-value average if inside) and
  // takes the one with the fewest flipped incident images, ties to the one nearest the average.
  // Chart validity is kept, so this never re-tangles the chart. Images are updated in img_.
  void relocate_in_chart(int num_free, TriangleLocator& locator) {
    std::vector<Eigen::Vector2d> poly, cands;
    for (int pass = 0; pass < opt_.relocation_passes; ++pass) {
      bool improved = false;
      for (int i = 0; i < num_free; ++i) {
        const int v = all_[static_cast<size_t>(i)];
        const int now = bad_around(v);
        if (now == 0) continue;
        const Eigen::Vector2d avg = neighbour_average(v);
        bool avg_inside = false;
        if (!kernel_of(i, opt_.margin, &poly, avg, &avg_inside) &&
            !kernel_of(i, 0.1 * opt_.margin, &poly, avg, &avg_inside))
          continue;
        Eigen::Vector2d centroid;
        polygon_centroid(poly, 0.0, &centroid);
        cands.clear();
        if (avg_inside) cands.push_back(avg);
        cands.push_back(centroid);
        for (const Eigen::Vector2d& q : poly) {
          cands.push_back(0.5 * (q + centroid));
          cands.push_back(0.15 * centroid + 0.85 * q);
        }
        ClosestPoint& img = img_[static_cast<size_t>(v)];
        const ClosestPoint keep = img;
        const Eigen::Vector2d keep_p = P_[static_cast<size_t>(i)];
        const int hint = local_face_[static_cast<size_t>(keep.face)];
        int best = now;
        double best_d = 0;
        ClosestPoint best_img = keep;
        Eigen::Vector2d best_p = keep_p;
        for (const Eigen::Vector2d& q : cands) {
          img = to_surface(locator, q, hint);
          const int fl = bad_around(v);
          const double d = (q - avg).squaredNorm();
          if (fl < best || (fl == best && best < now && d < best_d)) {
            best = fl;
            best_d = d;
            best_img = img;
            best_p = q;
          }
        }
        img = best_img;
        P_[static_cast<size_t>(i)] = best_p;
        if (best < now) improved = true;
      }
      if (!improved) break;
    }
  }

  const ChartUntangleOptions& opt_;
  const Mesh& S_;
  const Mesh& T_;
  const AabbTree& tree_;
  const Eigen::MatrixXd& N_;
  std::vector<ClosestPoint>& img_;
  const VertexFaces &sf_, &tf_;
  const std::vector<std::array<int, 3>>& tadj_;
  const EdgeWeights& w_;
  std::vector<char> flags_;
  std::vector<int> vmark_, slot_, fmark_, local_face_, tvert_, smark_, cmark_, dmark_;
  double target_edge_ = 0;  // mean edge length of the target
  long long work_ = 0;      // kernel computations (and Tutte sweeps, scaled) so far
  long long budget_ = 0;    // ... allowed
  int vstamp_ = 0, fstamp_ = 0, sstamp_ = 0, cstamp_ = 0, dstamp_ = 0;
  std::vector<int> all_, faces_, region_;
  std::vector<Eigen::Vector2d> P_, tmp_;
  int optimised_ = 0, optimised_ok_ = 0;
  long long optimise_evaluations_ = 0;
};

}  // namespace

ChartUntangleStats untangle_in_charts(const ChartUntangleOptions& options, const Mesh& source,
                                      const Mesh& target, const AabbTree& tree,
                                      const Eigen::MatrixXd& target_normals,
                                      std::vector<ClosestPoint>& images,
                                      const UntangleGeometry* geometry,
                                      const std::vector<char>* flipped) {
  if (static_cast<int>(images.size()) != source.num_vertices())
    throw AlgorithmError("untangle_in_charts: " + std::to_string(images.size()) + " images for " +
                         std::to_string(source.num_vertices()) + " source vertices");
  if (options.attempts < 0 || options.rings < 0 || options.ring_step < 0 ||
      options.target_rings < 0 || options.kernel_passes < 1 || !(options.margin >= 0) ||
      !(options.margin < 0.5))
    throw UsageError(
        "untangle_in_charts: invalid options (need attempts, rings, ring_step, target_rings >= 0, "
        "kernel_passes >= 1, 0 <= margin < 0.5)");
  ChartUntangleStats st;
  if (options.attempts == 0 || source.num_faces() == 0) return st;
  if (geometry && !geometry->fits(source, target))
    throw AlgorithmError("untangle_in_charts: the shared geometry was built for other meshes");
  const std::vector<ClosestPoint> input = images;
  std::unique_ptr<UntangleGeometry> own;
  if (!geometry) {
    own = std::make_unique<UntangleGeometry>(source, target);
    geometry = own.get();
  }
  ChartUntangler u(options, source, target, tree, target_normals, images, *geometry, flipped);
  st.flipped_before = u.flips();
  if (st.flipped_before > 0) u.run(&st);
  st.work = u.work();
  st.optimised = u.optimised();
  st.optimised_untangled = u.optimised_untangled();
  st.flipped_after = u.flips();
  for (size_t v = 0; v < images.size(); ++v)
    if (images[v].face != input[v].face || images[v].point != input[v].point) ++st.moved_vertices;
  return st;
}

}  // namespace xparam
