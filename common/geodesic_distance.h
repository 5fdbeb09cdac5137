// Geodesic distances on a closed triangle mesh.
//
// Two solvers, combined by `pair_distances`:
//  * Heat method (Crane, Weischedel & Wardetzky 2013) on the intrinsic Delaunay triangulation
//    of the mesh (Bobenko & Springborn 2007; same vertices and surface, edges flipped
//    intrinsically): heat flow (M + t L) u = delta_source for t = heat_time_factor * h^2
//    (h = mean edge length), X = -grad u / |grad u| per intrinsic triangle, Poisson
//    L phi = -div X, and the additive constant fitted to the Steiner-graph distances on the
//    annulus 2h..4h around the source. Both matrices are factorised once (Eigen
//    SimplicialLDLT; the Poisson system pinned at vertex 0); a query costs two pairs of sparse
//    triangular solves plus O(F), and gives distances to every vertex. (With the extrinsic
//    cotangent Laplacian, meshes with obtuse triangles lose the exponentially small far-field
//    heat to round-off: on tosca_5k/cat0 distances beyond ~20 h came out 25-30 % below the
//    Euclidean ones. The intrinsic Delaunay Laplacian is an M-matrix, whose triangular solves
//    do not cancel.) Beyond ~700 h from the source the heat underflows.
//  * Steiner-graph Dijkstra (Lanthier, Maheshwari & Sack 1997) on the extrinsic mesh:
//    `steiner_points` extra nodes on every edge, every pair of nodes on a face's boundary joined
//    by a straight segment inside the face. Paths are real surface paths, so it over-estimates
//    the polyhedral geodesic slightly. Pairs in one face, in two faces sharing an edge or in
//    the fan around a shared vertex are exact (straight line in the unfolding). Searches stop
//    at the target or at a radius, so it serves short distances, where the heat method is
//    smoothed (its error there is of the order of h).
//
// Accuracy (tests/test_geodesic.cpp prints GEODESIC_ACCURACY lines and asserts these with a
// margin). Unit sphere, icosphere level 5 (10242 vertices, h = 0.0378), against the analytic
// great-circle distance (so the polyhedral discretisation error is included):
//   heat, vertex source, distances >= 10 h:     relative error mean 0.47 %, max 1.2 %;
//                                               absolute error over all vertices max 0.57 h
//   heat, point source inside a face:           mean 0.47 %, max 1.3 %
//   heat, vertices jittered (975 flips):        mean 0.64 %, max 1.1 %
//   Steiner, 4 points an edge, <= 19 h:         mean 0.72 %, max 1.1 %, absolute max 0.17 h
//                (2 points: 2.0 % / 3.0 %; 6 points: 0.37 % / 0.53 % at 1.8x the time)
//   pair_distances (hybrid), random pairs:      relative max 1.0 % (pairs > 2 h), absolute
//                                               max 0.0003 h (pairs <= 2 h)
// Real (irregular) meshes, heat vs Steiner with 6 points an edge, distances 12..80 h:
//   TOSCA horse5 / wolf0 / tosca_5k cat0: |difference| median 1-2 %, p90 3-6 %, p99 5-10 %,
//   unbiased (signed median within +-0.9 %). Short distances use the Steiner graph instead.
// Cost (19248-vertex TOSCA horse, one core): set-up 0.1 s; heat query 5.8 ms (0.5 ms of it the
// offset fit); Steiner search to 12 h 3.3 ms.
#pragma once

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <array>
#include <utility>
#include <vector>

#include "common/mesh.h"

namespace xparam {

/// A point on a mesh surface: a face and barycentric coordinates for its corners F(face, 0..2).
struct SurfacePoint {
  int face = -1;
  Eigen::Vector3d bary = Eigen::Vector3d(1.0, 0.0, 0.0);
};

struct GeodesicOptions {
  /// Heat method time step t = heat_time_factor * h^2, h = mean edge length (Crane et al.: 1).
  double heat_time_factor = 1.0;
  /// Steiner points per edge for the short-range solver (work grows like its square).
  int steiner_points = 4;
  /// pair_distances: pairs whose straight-line distance is below r = min(near_radius,
  /// 0.1 sqrt(#V)) * h use the Steiner graph (searched up to geodesic distance 2 r), the others
  /// the heat method. (The cap: on coarse meshes a heat solve is cheaper than a long search.)
  double near_radius = 12.0;
  /// Threads for the batched queries (0: all cores); results do not depend on it.
  int threads = 0;
};

/// What a pair_distances call did (for logs and timing).
struct GeodesicStats {
  int pairs = 0;
  int steiner_pairs = 0;  ///< answered by the Steiner graph
  int heat_pairs = 0;     ///< answered by the heat method
  int heat_solves = 0;    ///< distinct heat sources
};

class GeodesicDistance {
 public:
  /// Factorises the heat and Poisson systems of `mesh` (a connected closed triangle mesh).
  /// Throws AlgorithmError if a factorisation fails (e.g. several components).
  explicit GeodesicDistance(const Mesh& mesh, const GeodesicOptions& options = GeodesicOptions());
  ~GeodesicDistance();
  GeodesicDistance(const GeodesicDistance&) = delete;
  GeodesicDistance& operator=(const GeodesicDistance&) = delete;

  const GeodesicOptions& options() const { return options_; }
  double mean_edge_length() const { return h_; }
  int num_vertices() const { return static_cast<int>(V_.rows()); }
  int num_faces() const { return static_cast<int>(F_.rows()); }
  /// Edge flips that made the intrinsic Delaunay triangulation (0 for a Delaunay mesh).
  int intrinsic_flips() const { return intrinsic_flips_; }

  /// Position of a surface point.
  Eigen::Vector3d position(const SurfacePoint& p) const;
  /// Linear interpolation of per-vertex values at a surface point.
  double interpolate(const Eigen::VectorXd& per_vertex, const SurfacePoint& p) const;
  /// The surface point at vertex v (its lowest-index incident face).
  SurfacePoint vertex_point(int v) const;

  /// Heat-method distance from `source` to every vertex (#V values, >= 0).
  Eigen::VectorXd heat_distances(const SurfacePoint& source) const;

  /// Steiner-graph distance between two surface points, or +infinity if it exceeds
  /// `max_distance`. Thread-safe.
  double steiner_distance(const SurfacePoint& a, const SurfacePoint& b, double max_distance) const;
  /// Steiner-graph distance from `source` to every vertex (+infinity beyond `max_distance`).
  Eigen::VectorXd steiner_distances(const SurfacePoint& source, double max_distance) const;

  /// Geodesic distance for each pair (first[k], second[k]): Steiner graph for near pairs, heat
  /// method otherwise (sources shared between pairs with a common end point), never below the
  /// straight-line distance. Parallel; deterministic.
  std::vector<double> pair_distances(
      const std::vector<std::pair<SurfacePoint, SurfacePoint>>& pairs,
      GeodesicStats* stats = nullptr) const;

 private:
  double steiner_search(const SurfacePoint& a, const SurfacePoint* b, double max_distance,
                        Eigen::VectorXd* per_vertex) const;
  void point_faces(const SurfacePoint& p, std::vector<int>& faces) const;
  /// Shortest path from a (in face fa) to b (in face fb) inside the fan of faces around their
  /// common vertex v (either way round), by unfolding; through v when that is shorter.
  double fan_distance(const Eigen::Vector3d& a, int fa, const Eigen::Vector3d& b, int fb,
                      int v) const;

  GeodesicOptions options_;
  Eigen::MatrixXd V_;
  Eigen::MatrixXi F_;
  double h_ = 0.0;
  // Heat method on the intrinsic Delaunay triangulation (#F faces, same vertices):
  Eigen::MatrixXi heat_vertex_;  ///< #F by 3 corner vertices
  Eigen::MatrixXd heat_layout_;  ///< #F by 3: 2D corners (0,0), (a,0), (b,c) stored as a, b, c
  Eigen::MatrixXd heat_cot_;     ///< #F by 3 cotangent of the angle at corner k
  Eigen::VectorXd heat_area_;    ///< #F
  int intrinsic_flips_ = 0;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> heat_solver_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> poisson_solver_;  ///< pinned at vertex 0
  std::vector<int> vertex_face_offset_, vertex_faces_;  ///< CSR vertex -> incident faces
  std::vector<std::array<int, 2>> edge_vertices_;       ///< unique edges (lower id first)
  std::vector<std::array<int, 2>> edge_faces_;          ///< the (up to) two faces of an edge
  Eigen::MatrixXi face_edges_;                          ///< #F by 3: edge between corners k and k+1
  std::vector<Eigen::Vector3d> node_position_;          ///< vertices, then steiner_points per edge
};

}  // namespace xparam
