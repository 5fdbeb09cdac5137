#include "evaluate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>

#include "common/aabb_tree.h"
#include "common/errors.h"
#include "common/log.h"
#include "common/map_orientation.h"
#include "common/triangle_frame.h"

namespace xparam {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// An image triangle is degenerate when its area is below this fraction of the (scaled) source
/// triangle's area (sigma1 * sigma2 < 1e-12), a source triangle when its area is below this
/// fraction of the mean source face area.
constexpr double kDegenerateArea = 1e-12;
/// metrics.json lists the ids of at most this many flipped faces.
constexpr int kListedFlips = 1000;

// Linear-interpolation percentile (numpy's default) of sorted values.
double percentile_sorted(const std::vector<double>& s, double q) {
  if (s.empty()) return kNaN;
  const double pos = q * static_cast<double>(s.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, s.size() - 1);
  return s[lo] + (pos - static_cast<double>(lo)) * (s[hi] - s[lo]);
}

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

// Seeded subset of k indices of [0, n), ascending (partial Fisher-Yates on mt19937_64, whose
// output sequence is fixed by the C++ standard).
std::vector<int> sample_indices(int n, int k, int seed) {
  std::vector<int> idx(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) idx[static_cast<size_t>(i)] = i;
  if (k <= 0 || k >= n) return idx;
  std::mt19937_64 rng(static_cast<uint64_t>(static_cast<int64_t>(seed)));
  for (int i = 0; i < k; ++i) {
    const uint64_t r = rng() % static_cast<uint64_t>(n - i);
    std::swap(idx[static_cast<size_t>(i)], idx[static_cast<size_t>(i) + r]);
  }
  idx.resize(static_cast<size_t>(k));
  std::sort(idx.begin(), idx.end());
  return idx;
}

}  // namespace

json summary_statistics(std::vector<double> values, const std::vector<double>* weights) {
  json j;
  j["count"] = values.size();
  double sum = 0.0, wsum = 0.0, wtot = 0.0;
  for (size_t i = 0; i < values.size(); ++i) {
    sum += values[i];
    if (weights) {
      wsum += (*weights)[i] * values[i];
      wtot += (*weights)[i];
    }
  }
  const double mean = values.empty() ? kNaN : sum / static_cast<double>(values.size());
  std::sort(values.begin(), values.end());
  j["mean"] = number_or_null(mean);
  j["median"] = number_or_null(percentile_sorted(values, 0.5));
  j["p95"] = number_or_null(percentile_sorted(values, 0.95));
  j["max"] = number_or_null(values.empty() ? kNaN : values.back());
  if (weights) j["area_weighted_mean"] = number_or_null(wtot > 0.0 ? wsum / wtot : kNaN);
  return j;
}

GroundTruth ground_truth_from_map(const SurfaceMap& map, const std::string& format) {
  GroundTruth gt;
  gt.format = format;
  for (int i = 0; i < map.size(); ++i) {
    const size_t s = static_cast<size_t>(i);
    if (map.target_face[s] < 0) {
      ++gt.skipped;
      continue;
    }
    gt.source_vertex.push_back(i);
    gt.target.push_back(SurfacePoint{map.target_face[s], map.bary[s]});
  }
  return gt;
}

EvaluateResult run_evaluate(const EvaluateOptions& opt, const Mesh& source, const Mesh& target,
                            const SurfaceMap& map, const GroundTruth* gt,
                            const std::vector<int>* face_part) {
  const int nv = source.num_vertices(), nf = source.num_faces();
  if (map.size() != nv)
    throw AlgorithmError("run_evaluate: map has " + std::to_string(map.size()) +
                         " entries for a source mesh with " + std::to_string(nv) + " vertices");
  EvaluateResult res;
  json& m = res.metrics;
  m["source_vertices"] = nv;
  m["source_faces"] = nf;
  m["target_vertices"] = target.num_vertices();
  m["target_faces"] = target.num_faces();
  Stopwatch sw;

  // --- Images and coverage -------------------------------------------------------------------
  const double tol = opt.surface_tolerance * bbox_diagonal(target);
  const AabbTree tree(target);
  std::vector<Eigen::Vector3d> image(static_cast<size_t>(nv), Eigen::Vector3d::Zero());
  std::vector<char> mapped(static_cast<size_t>(nv), 0);
  res.covered.assign(static_cast<size_t>(nv), 0);
  int covered = 0, unmapped = 0, off_surface = 0, inconsistent = 0;
  for (int i = 0; i < nv; ++i) {
    const size_t s = static_cast<size_t>(i);
    const int f = map.target_face[s];
    if (f < 0 || f >= target.num_faces() || !map.bary[s].allFinite()) {
      ++unmapped;
      continue;
    }
    mapped[s] = 1;
    image[s] = surface_point_position(target, f, map.bary[s]);
    bool ok = true;
    if (!map.position[s].allFinite() || (map.position[s] - image[s]).norm() > tol) {
      ok = false;  // the stored position is not the point (face, bary) describes
      ++inconsistent;
    } else if (map.bary[s].minCoeff() < 0.0 &&
               std::sqrt(tree.closest_point(image[s], f).sq_distance) > tol) {
      ok = false;  // outside its triangle and off the surface
      ++off_surface;
    }
    res.covered[s] = ok;
    covered += ok;
  }
  m["coverage"] = nv ? static_cast<double>(covered) / nv : 0.0;
  m["covered_vertices"] = covered;
  m["coverage_failures"] = {{"unmapped", unmapped},
                            {"off_surface", off_surface},
                            {"inconsistent_position", inconsistent}};

  // --- Flips and distortion --------------------------------------------------------------------
  const double area_s = surface_area(source), area_t = surface_area(target);
  const double scale = area_s > 0.0 ? std::sqrt(area_t / area_s) : 1.0;
  const double min_source_area = kDegenerateArea * (nf ? area_s / nf : 0.0);
  const Eigen::MatrixXd tnormal = face_unit_normals(target);
  res.flipped.assign(static_cast<size_t>(nf), 0);
  res.degenerate.assign(static_cast<size_t>(nf), 0);
  res.sigma1.assign(static_cast<size_t>(nf), kNaN);
  res.sigma2.assign(static_cast<size_t>(nf), kNaN);
  std::vector<double> l2, area_d, conformal, dirichlet, weight;
  int flipped = 0, degenerate = 0, degenerate_source = 0, unmapped_faces = 0;
  for (int f = 0; f < nf; ++f) {
    const size_t fs = static_cast<size_t>(f);
    const int v[3] = {source.F(f, 0), source.F(f, 1), source.F(f, 2)};
    if (!mapped[static_cast<size_t>(v[0])] || !mapped[static_cast<size_t>(v[1])] ||
        !mapped[static_cast<size_t>(v[2])]) {
      ++unmapped_faces;
      continue;
    }
    const Eigen::Vector3d x0 = scale * source.V.row(v[0]).transpose(),
                          x1 = scale * source.V.row(v[1]).transpose(),
                          x2 = scale * source.V.row(v[2]).transpose();
    const double a_src = 0.5 * (x1 - x0).cross(x2 - x0).norm();
    if (!(a_src > min_source_area * scale * scale)) {
      ++degenerate_source;
      res.degenerate[fs] = 1;
      continue;
    }
    const Eigen::Vector3d& p0 = image[static_cast<size_t>(v[0])];
    const Eigen::Vector3d& p1 = image[static_cast<size_t>(v[1])];
    const Eigen::Vector3d& p2 = image[static_cast<size_t>(v[2])];
    const Eigen::Vector3d n_img = (p1 - p0).cross(p2 - p0);
    const double a_img = 0.5 * n_img.norm();
    if (!(a_img > kDegenerateArea * a_src) || !((p1 - p0).norm() > 0.0)) {
      ++degenerate;
      res.degenerate[fs] = 1;
      continue;
    }
    // Against the target face closest to the image centroid (common/map_orientation.h).
    if (image_triangle_flipped(tree, tnormal, p0, p1, p2,
                               map.target_face[static_cast<size_t>(v[0])])) {
      res.flipped[fs] = 1;
      ++flipped;
    }
    const Eigen::Matrix2d Q = triangle_frame(x0, x1, x2), P = triangle_frame(p0, p1, p2);
    const Eigen::Matrix2d J = P * Q.inverse();
    double s1, s2;
    singular_values_2x2(J, &s1, &s2);
    if (!(s2 > 0.0) || !std::isfinite(s1)) {
      ++degenerate;
      res.degenerate[fs] = 1;
      continue;
    }
    res.sigma1[fs] = s1;
    res.sigma2[fs] = s2;
    l2.push_back(std::sqrt(0.5 * (s1 * s1 + s2 * s2)));
    area_d.push_back(s1 * s2);
    conformal.push_back(s1 / s2);
    dirichlet.push_back(s1 * s1 + s2 * s2 + 1.0 / (s1 * s1) + 1.0 / (s2 * s2));
    weight.push_back(a_src);
  }
  m["flipped_count"] = flipped;
  {
    // The ids of the first few flipped source faces: where to look (render, a mesh viewer).
    std::vector<int> ids;
    for (int f = 0; f < nf && static_cast<int>(ids.size()) < kListedFlips; ++f)
      if (res.flipped[static_cast<size_t>(f)]) ids.push_back(f);
    m["flipped_faces"] = ids;
  }
  m["flipped_fraction"] = nf ? static_cast<double>(flipped) / nf : 0.0;
  m["degenerate_count"] = degenerate;
  m["degenerate_source_faces"] = degenerate_source;
  m["unmapped_faces"] = unmapped_faces;
  m["distortion"] = {{"scale", scale},
                     {"triangles", l2.size()},
                     {"l2_stretch", summary_statistics(l2, &weight)},
                     {"area", summary_statistics(area_d, &weight)},
                     {"conformal", summary_statistics(conformal, &weight)},
                     {"symmetric_dirichlet", summary_statistics(dirichlet, &weight)}};
  log_verbose("coverage, flips, distortion: " + std::to_string(sw.seconds()) + " s");

  // --- Seams -----------------------------------------------------------------------------------
  if (face_part) {
    if (static_cast<int>(face_part->size()) != nf)
      throw AlgorithmError("run_evaluate: face_part has the wrong size");
    // Each undirected edge once, with its two faces.
    std::vector<std::array<int, 4>> edges;  // a, b, face, face
    edges.reserve(static_cast<size_t>(3 * nf));
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = source.F(f, k), b = source.F(f, (k + 1) % 3);
        edges.push_back({std::min(a, b), std::max(a, b), f, -1});
      }
    std::sort(edges.begin(), edges.end());
    std::vector<double> boundary, interior;
    for (size_t i = 0; i + 1 < edges.size(); ++i) {
      if (edges[i][0] != edges[i + 1][0] || edges[i][1] != edges[i + 1][1]) continue;
      const int pa = (*face_part)[static_cast<size_t>(edges[i][2])];
      const int pb = (*face_part)[static_cast<size_t>(edges[i + 1][2])];
      const size_t a = static_cast<size_t>(edges[i][0]), b = static_cast<size_t>(edges[i][1]);
      ++i;
      if (pa < 0 || pb < 0 || !mapped[a] || !mapped[b]) continue;
      const double ls =
          scale * (source.V.row(static_cast<int>(a)) - source.V.row(static_cast<int>(b))).norm();
      if (!(ls > 0.0)) continue;
      const double ratio = (image[a] - image[b]).norm() / ls;
      (pa == pb ? interior : boundary).push_back(ratio);
    }
    std::sort(boundary.begin(), boundary.end());
    std::sort(interior.begin(), interior.end());
    const double bp = percentile_sorted(boundary, 0.99), ip = percentile_sorted(interior, 0.99);
    m["seams"] = {{"boundary_edges", boundary.size()},
                  {"interior_edges", interior.size()},
                  {"boundary_p99", number_or_null(bp)},
                  {"interior_p99", number_or_null(ip)},
                  {"boundary_median", number_or_null(percentile_sorted(boundary, 0.5))},
                  {"interior_median", number_or_null(percentile_sorted(interior, 0.5))},
                  {"ratio", number_or_null(ip > 0.0 ? bp / ip : kNaN)}};
  }

  // --- Ground truth ----------------------------------------------------------------------------
  if (gt) {
    Stopwatch gsw;
    const double norm = std::sqrt(area_t);
    const std::vector<int> chosen = sample_indices(gt->size(), opt.samples, opt.seed);
    std::vector<std::pair<SurfacePoint, SurfacePoint>> pairs;
    int gt_unmapped = 0;
    for (int k : chosen) {
      const int v = gt->source_vertex[static_cast<size_t>(k)];
      if (v < 0 || v >= nv || !mapped[static_cast<size_t>(v)]) {
        ++gt_unmapped;
        continue;
      }
      res.evaluated.push_back(k);
      pairs.push_back(
          {gt->target[static_cast<size_t>(k)], SurfacePoint{map.target_face[static_cast<size_t>(v)],
                                                            map.bary[static_cast<size_t>(v)]}});
    }
    std::vector<double> dist(pairs.size());
    GeodesicStats stats;
    // One solver for the sample and the per-vertex errors (its set-up factorises two systems).
    std::unique_ptr<GeodesicDistance> geo;
    auto distances = [&](const std::vector<std::pair<SurfacePoint, SurfacePoint>>& pp,
                         GeodesicStats* st) {
      std::vector<double> d(pp.size());
      if (opt.euclidean) {
        for (size_t k = 0; k < pp.size(); ++k)
          d[k] = (surface_point_position(target, pp[k].first.face, pp[k].first.bary) -
                  surface_point_position(target, pp[k].second.face, pp[k].second.bary))
                     .norm();
        return d;
      }
      if (pp.empty()) return d;
      if (!geo) {
        GeodesicOptions go;
        go.heat_time_factor = opt.heat_time;
        go.steiner_points = opt.steiner_points;
        go.near_radius = opt.near_radius;
        go.threads = opt.threads;
        Stopwatch fsw;
        geo = std::make_unique<GeodesicDistance>(target, go);
        log_verbose("geodesic set-up (factorisations): " + std::to_string(fsw.seconds()) + " s");
      }
      return geo->pair_distances(pp, st);
    };
    dist = distances(pairs, &stats);
    res.errors.resize(dist.size());
    for (size_t k = 0; k < dist.size(); ++k) res.errors[k] = dist[k] / norm;
    json g = summary_statistics(res.errors);
    g.erase("count");
    g["format"] = gt->format;
    g["distance"] = opt.euclidean ? "euclidean" : "geodesic";
    g["normalisation"] = norm;
    g["pairs"] = gt->size();
    g["evaluated"] = res.errors.size();
    g["skipped"] = gt->skipped;
    g["unmapped"] = gt_unmapped;
    json curve = json::array();
    std::vector<double> sorted = res.errors;
    std::sort(sorted.begin(), sorted.end());
    for (int t = 0; t <= 25; ++t) {
      const double thr = t / 100.0;
      const size_t below =
          static_cast<size_t>(std::upper_bound(sorted.begin(), sorted.end(), thr) - sorted.begin());
      curve.push_back({thr, sorted.empty() ? 0.0 : static_cast<double>(below) / sorted.size()});
    }
    g["curve"] = curve;
    if (!opt.euclidean)
      g["geodesic"] = {{"steiner_pairs", stats.steiner_pairs},
                       {"heat_pairs", stats.heat_pairs},
                       {"heat_solves", stats.heat_solves}};
    m["ground_truth"] = g;
    log_info("ground truth: " + std::to_string(res.errors.size()) + " pairs (" +
             std::to_string(stats.steiner_pairs) + " Steiner, " + std::to_string(stats.heat_pairs) +
             " heat in " + std::to_string(stats.heat_solves) + " solves) in " +
             std::to_string(gsw.seconds()) + " s");

    // Per-vertex errors. Geodesic: the sample's values where a vertex was sampled, one more
    // batch of pairs for every other vertex with a ground-truth pair and an image. Euclidean:
    // every such vertex the same way (cheap).
    if (opt.vertex_errors) {
      Stopwatch vsw;
      const bool geodesic = opt.vertex_errors_geodesic && !opt.euclidean;
      res.vertex_errors_geodesic = geodesic;
      res.vertex_errors.assign(static_cast<size_t>(nv), kNaN);
      std::vector<int> pair_of(static_cast<size_t>(nv), -1);  // the pair used for each vertex
      std::vector<char> sampled(static_cast<size_t>(nv), 0);
      for (size_t j = 0; j < res.evaluated.size(); ++j) {
        const size_t v =
            static_cast<size_t>(gt->source_vertex[static_cast<size_t>(res.evaluated[j])]);
        if (pair_of[v] >= 0) continue;
        pair_of[v] = res.evaluated[j];
        sampled[v] = 1;
        if (geodesic) res.vertex_errors[v] = res.errors[j];
      }
      for (int k = 0; k < gt->size(); ++k) {
        const int v = gt->source_vertex[static_cast<size_t>(k)];
        if (v >= 0 && v < nv && mapped[static_cast<size_t>(v)] &&
            pair_of[static_cast<size_t>(v)] < 0)
          pair_of[static_cast<size_t>(v)] = k;
      }
      std::vector<int> rest_vertex;
      std::vector<std::pair<SurfacePoint, SurfacePoint>> rest;
      for (int v = 0; v < nv; ++v) {
        const int k = pair_of[static_cast<size_t>(v)];
        if (k < 0 || (geodesic && sampled[static_cast<size_t>(v)])) continue;
        rest_vertex.push_back(v);
        rest.push_back({gt->target[static_cast<size_t>(k)],
                        SurfacePoint{map.target_face[static_cast<size_t>(v)],
                                     map.bary[static_cast<size_t>(v)]}});
      }
      std::vector<double> d(rest.size());
      if (geodesic) {
        d = distances(rest, &res.vertex_errors_stats);
      } else {
        for (size_t j = 0; j < rest.size(); ++j)
          d[j] = (surface_point_position(target, rest[j].first.face, rest[j].first.bary) -
                  surface_point_position(target, rest[j].second.face, rest[j].second.bary))
                     .norm();
      }
      for (size_t j = 0; j < d.size(); ++j)
        res.vertex_errors[static_cast<size_t>(rest_vertex[j])] = d[j] / norm;
      res.vertex_errors_count = 0;
      for (double e : res.vertex_errors) res.vertex_errors_count += std::isfinite(e) ? 1 : 0;
      const GeodesicStats& vs = res.vertex_errors_stats;
      log_info("per-vertex " + std::string(geodesic ? "geodesic" : "Euclidean") +
               " errors: " + std::to_string(res.vertex_errors_count) + " of " + std::to_string(nv) +
               " vertices (" +
               (geodesic ? std::to_string(res.vertex_errors_count - static_cast<int>(rest.size())) +
                               " from the sample, " + std::to_string(rest.size()) +
                               " more: " + std::to_string(vs.steiner_pairs) + " Steiner, " +
                               std::to_string(vs.heat_pairs) + " heat in " +
                               std::to_string(vs.heat_solves) + " solves"
                         : std::string("straight-line distances")) +
               ") in " + std::to_string(vsw.seconds()) + " s");
    }
  }
  return res;
}

std::string format_vertex_errors(const EvaluateResult& r) {
  const json& m = r.metrics;
  if (!m.contains("ground_truth"))
    throw AlgorithmError("format_vertex_errors: the result has no ground-truth block");
  const json& g = m["ground_truth"];
  const bool metrics_geodesic = g.value("distance", std::string()) == "geodesic";
  const bool geodesic = r.vertex_errors_geodesic;
  const int nv = static_cast<int>(r.vertex_errors.size());
  char norm[64];
  std::snprintf(norm, sizeof norm, "%.6g", g.value("normalisation", 0.0));
  std::string s = "# xparam-evaluate " + std::string(xparam_version()) +
                  ": ground-truth error per source vertex, one line per vertex in source vertex "
                  "order\n";
  s += std::string("# value: ") +
       (geodesic ? "geodesic distance on the target surface"
                 : "Euclidean (straight-line) distance") +
       " from the vertex's image to its ground-truth point (" + g.value("format", std::string()) +
       "), divided by sqrt(target area) = " + norm + "\n";
  s += "# " + std::to_string(r.vertex_errors_count) + " of " + std::to_string(nv) +
       " vertices have a value (every vertex with a ground-truth pair and an image); nan: none\n";
  if (geodesic)
    s += "# the " + std::to_string(r.errors.size()) +
         " vertices of the metrics' sample have exactly the metrics' values\n";
  else if (metrics_geodesic)
    s += "# a lower bound of the geodesic error (close to it except where the straight line "
         "crosses a gap, e.g. between legs); the metrics use geodesic distances on " +
         std::to_string(r.errors.size()) +
         " sampled pairs (xparam-evaluate --errors-distance "
         "geodesic: geodesic here too, slower)\n";
  s.reserve(s.size() + 16 * static_cast<size_t>(nv));
  char buf[64];
  for (double e : r.vertex_errors) {
    if (std::isfinite(e)) {
      std::snprintf(buf, sizeof buf, "%.9g\n", e);
      s += buf;
    } else {
      s += "nan\n";
    }
  }
  return s;
}

}  // namespace xparam
