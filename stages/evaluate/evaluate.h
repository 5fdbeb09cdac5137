// Quality metrics of a cross-parameterization (schema xparam.metrics/1): coverage, flipped
// triangles, distortion, seam continuity, and the error against a ground-truth correspondence.
#pragma once

#include <string>
#include <vector>

#include "common/geodesic_distance.h"
#include "common/json_io.h"
#include "common/map_io.h"
#include "common/mesh.h"

namespace xparam {

constexpr int kMetricsSchemaMajor = 1;

struct EvaluateOptions {
  /// Ground-truth pairs evaluated: a seeded random subset of this size (0: all). The default
  /// keeps a 20k-vertex pair with a bad map (every pair needing its own heat solve) near 5 s
  /// on 2 cores; good maps (short errors, Steiner graph) cost far less.
  int samples = 1000;
  /// Seed of the subset (std::mt19937_64, portable).
  int seed = 1;
  /// Euclidean instead of geodesic errors.
  bool euclidean = false;
  /// An image lies on the target surface if within this fraction of the target's bbox diagonal.
  double surface_tolerance = 1e-6;
  /// Geodesics: heat time step factor (t = factor * h^2).
  double heat_time = 1.0;
  /// Geodesics: Steiner points per edge of the short-range solver.
  int steiner_points = 4;
  /// Geodesics: pairs closer than this many mean target edge lengths use the Steiner graph.
  double near_radius = 12.0;
  /// Threads (0: all cores). Not part of the provenance: results do not depend on it.
  int threads = 0;
  /// Also compute EvaluateResult::vertex_errors: the error of every source vertex that has a
  /// ground-truth pair and an image, whatever `samples` is. Not part of the provenance: the
  /// metrics do not depend on it (nor on vertex_errors_geodesic).
  bool vertex_errors = false;
  /// Per-vertex errors as geodesic distances (the metrics' solver, pair by pair) instead of
  /// Euclidean ones. Measured on TOSCA horse0 -> horse5 (19248 vertices, identity ground truth,
  /// 2 busy cores): geodesic 22 s on top of the 1.7 s of the 1000-pair metrics, Euclidean
  /// 0.002 s. Euclidean / geodesic per vertex there: median 0.994, 5th percentile 0.80, below
  /// 0.6 for 1.2 % of the vertices (the straight line crosses a gap, e.g. between legs), within
  /// 6 % for every error above 0.08. Ignored (Euclidean) when `euclidean` is set.
  bool vertex_errors_geodesic = false;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(EvaluateOptions, samples, seed, euclidean, surface_tolerance,
                                   heat_time, steiner_points, near_radius)

/// A ground-truth correspondence: pairs (source vertex, true image on the target surface).
struct GroundTruth {
  std::string format;                ///< "map", "becos", "vertex_map", "identity" or "vts"
  std::vector<int> source_vertex;    ///< per pair
  std::vector<SurfacePoint> target;  ///< per pair
  int skipped = 0;                   ///< entries without correspondence (not in the pairs)
  int size() const { return static_cast<int>(source_vertex.size()); }
};

/// Ground truth from a map (every vertex with an image becomes a pair; -1 faces are skipped).
GroundTruth ground_truth_from_map(const SurfaceMap& map, const std::string& format);

struct EvaluateResult {
  /// The metrics document without "schema" and "provenance".
  json metrics;
  std::vector<char> covered;     ///< per source vertex
  std::vector<char> flipped;     ///< per source face
  std::vector<char> degenerate;  ///< per source face: degenerate image (or source) triangle
  /// Per source face (NaN where degenerate or unmapped): sigma1 >= sigma2 of the Jacobian.
  std::vector<double> sigma1, sigma2;
  std::vector<int> evaluated;  ///< ground-truth pairs evaluated (indices, ascending)
  std::vector<double> errors;  ///< their errors / sqrt(target area)
  /// With options.vertex_errors: per source vertex, its error / sqrt(target area), NaN where the
  /// vertex has no ground-truth pair or no image. A vertex with several pairs uses its first
  /// sampled pair, else its first pair. Geodesic (options.vertex_errors_geodesic and not
  /// options.euclidean): at the vertices of `evaluated` exactly the values of `errors`, the
  /// others from one more pair_distances call. Otherwise Euclidean distances for every vertex.
  std::vector<double> vertex_errors;
  bool vertex_errors_geodesic = false;  ///< the kind of distance in vertex_errors
  int vertex_errors_count = 0;          ///< finite entries of vertex_errors
  GeodesicStats vertex_errors_stats;    ///< solver use of the extra call (geodesic only)
};

/// Text of an errors file (what `xparam-report --ground-truth-errors` reads) from a result made
/// with options.vertex_errors and a ground truth: '#' header lines saying what the values are
/// (distance, normalisation, how many vertices have one), then one line per source vertex, in
/// source vertex order: the error with 9 significant digits, or "nan". Deterministic.
std::string format_vertex_errors(const EvaluateResult& result);

/// Evaluates `map` (images of the vertices of `source` on `target`; both repaired meshes).
/// `ground_truth` and `face_part` (part id per source face, -1 = none) are optional (null).
/// Inputs are validated by the readers (map_io, ground_truth.h); here a vertex whose face is -1
/// or out of range counts as unmapped. Throws AlgorithmError if the map size differs from the
/// source vertex count or the geodesic solver cannot be set up (e.g. several components).
EvaluateResult run_evaluate(const EvaluateOptions& options, const Mesh& source, const Mesh& target,
                            const SurfaceMap& map, const GroundTruth* ground_truth,
                            const std::vector<int>* face_part);

/// {mean, median, p95, max, area_weighted_mean (if weights), count} of `values`.
json summary_statistics(std::vector<double> values, const std::vector<double>* weights = nullptr);

}  // namespace xparam
