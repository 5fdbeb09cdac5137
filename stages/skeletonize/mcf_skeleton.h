// Mean-curvature-flow skeletons (Tagliasacchi, Alhashim, Olson, Zhang, SGP 2012), from scratch on
// OpenMesh + Eigen.
//
// The surface is contracted by implicit steps that solve, in least squares,
//   [ w_L L ]       [ 0           ]
//   [ w_H I ] x  =  [ w_H x       ]      (L: cotangent Laplacian of the current mesh, cotangents
//   [ w_M I ]       [ w_M pole    ]       clamped to [0, max_cot]; pole: medial point)
// over the free vertices (frozen ones are constants) through the normal equations
// (Eigen SimplicialLDLT, AMD ordering, refactored every step since remeshing changes the pattern;
// measured faster than SimplicialLLT and than incomplete-Cholesky CG on the examples).
// Input edges shorter than `min_edge_length` are collapsed before the first step. After each
// step the mesh is remeshed: edges shorter than `min_edge_length` collapse (shortest first, ties
// by edge index; midpoint, or the frozen end; link condition checked), edges whose two opposite
// angles exceed `max_triangle_angle` are split at the projection of the more obtuse corner.
// Vertices whose min_edge_length-neighbourhood is not a topological disk (Euler characteristic
// != 1) have reached the skeleton and are frozen. The flow stops when the area changes by less
// than area_tolerance * input area in a step. The meso-skeleton is then turned into a curve by
// collapsing the edges that still carry triangles, shortest first (ties by vertex ids), until no
// triangle is left. Every collapse is recorded in a union-find over input vertices, so every
// input vertex ends at exactly one node (RawSkeleton::vertex_node); vertices created by splits
// carry no input vertex, so some nodes may own none (finalize_skeleton removes them).
//
// Medial attraction: the Voronoi poles of the paper need a 3D Delaunay triangulation; instead
// each vertex gets the centre of its shrinking ball (Ma, Bae, Choi 2012): the largest ball
// tangent at the vertex (along the inward area-weighted normal) that contains no other vertex,
// started from half the distance to the surface along the inward normal ray (so it is inside)
// and shrunk through any vertex found inside it (kd-tree). Vertices whose ray does not leave
// the solid cleanly get no medial term. Measured: without it (omega_M = 0) the raw curve lies
// outside the surface at 3.5x more nodes on the cow (52 vs 15), 18 vs 0 on the triceratops, and
// the diplodocus needs 45 instead of 38 steps (2x the CPU time).
#pragma once

#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <vector>

#include "common/mesh.h"
#include "stages/skeletonize/raw_skeleton.h"

namespace xparam {

struct McfOptions {
  /// Weight of the Laplacian rows (L_ij = cot a + cot b).
  double omega_L = 1.0;
  /// Velocity / fidelity weight: larger values contract more slowly but more faithfully
  /// (the paper's w_H relative to w_L).
  double omega_H = 0.1;
  /// Medial attraction weight (the paper's w_M); 0 disables the medial term.
  double omega_M = 0.2;
  /// Edges shorter than this fraction of the bounding-box diagonal are collapsed.
  double min_edge_length = 0.002;
  /// Edges whose two opposite angles both exceed this (degrees) are split.
  double max_triangle_angle = 110.0;
  /// Stop when the area changes by less than this fraction of the input area in one step.
  double area_tolerance = 1e-4;
  /// Upper bound on contraction steps.
  int max_iterations = 100;
  /// Cotangent clamp (see CotangentOptions::max_cot).
  double max_cot = 1e5;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(McfOptions, omega_L, omega_H, omega_M, min_edge_length,
                                   max_triangle_angle, area_tolerance, max_iterations, max_cot)

/// What the contraction did (for logs, tests and benchmarks).
struct McfStats {
  int iterations = 0;
  int meso_vertices = 0;        ///< vertices of the meso-skeleton when the contraction stopped
  int fixed_vertices = 0;       ///< of those, frozen as skeletal
  int poles_used = 0;           ///< input vertices with a medial point inside the surface
  double final_area_ratio = 0;  ///< meso-skeleton area / input area
};

/// Medial point per vertex by the shrinking-ball method (Ma, Bae, Choi 2012): the centre of the
/// largest ball touching the surface at the vertex (along the inward vertex normal) that
/// contains no other vertex. P #V by 3 (the vertex itself where none was found). `valid`
/// (optional) receives whether each point was found (it then lies inside the surface).
/// `query` (optional, #V): compute only the vertices marked non-zero.
Eigen::MatrixXd shrinking_ball_medial_points(const Mesh& mesh, std::vector<char>* valid = nullptr,
                                             const std::vector<char>* query = nullptr);

/// The raw MCF skeleton of a closed, manifold, single-component mesh. Deterministic.
/// Throws AlgorithmError on non-finite values or a failed factorization.
RawSkeleton compute_mcf_skeleton(const Mesh& mesh, const McfOptions& options = McfOptions(),
                                 McfStats* stats = nullptr);

}  // namespace xparam
