// Mean-curvature-flow skeletons (Tagliasacchi, Alhashim, Olson, Zhang, SGP 2012), from scratch on
// OpenMesh + Eigen.
//
// The surface is contracted by implicit steps that solve, in least squares,
//   [ w_L L ]       [ 0           ]
//   [ w_H I ] x  =  [ w_H x       ]      (L: clamped cotangent Laplacian of the current mesh)
//   [ w_M I ]       [ w_M pole    ]      (pole: medial point of the vertex, shrinking ball)
// through the normal equations (SimplicialLDLT). After each step the mesh is remeshed (edges
// shorter than `min_edge_length` collapse, edges opposite two obtuse angles split) and vertices
// whose neighbourhood has become non-disk-like (skeletal) are frozen. When the area stops
// changing, the meso-skeleton is turned into a curve by collapsing the edges of its remaining
// triangles, shortest first. The collapse history gives every input vertex its node.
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
