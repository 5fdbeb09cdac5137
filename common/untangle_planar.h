// Untangling of a planar triangulation with fixed vertices by minimising a regularised
// distortion energy (Garanzha, Kaporin, Kudryavtseva, Protais, Ray, Sokolov 2021, "Foldover-free
// maps in 50 lines of code").
//
// Each triangle t has a reference shape (a 2D triangle, e.g. a source triangle laid out
// isometrically) and a Jacobian J_t from the reference to its current position. The energy
//   E_eps = sum_t A_t [ (1 - theta) |J_t|_F^2 + theta (det J_t^2 + 1) ] / chi(det J_t, eps),
//   chi(D, eps) = (D + sqrt(eps^2 + D^2)) / 2,
// is finite for every configuration (also inverted ones) as long as eps > 0, and tends to a
// barrier as eps -> 0; minimising it (L-BFGS) while eps is lowered by the paper's rule drives
// every determinant positive when a fold-free placement exists. The references are scaled so
// that their total area is the current total signed area (fixed by the fixed vertices when the
// free vertices are interior), so det J = 1 is attainable on average.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <vector>

namespace xparam {

struct PlanarUntangleOptions {
  /// Weight of the area term (det^2 + 1) / chi against the shape term |J|^2 / chi.
  double theta = 1.0 / 128.0;
  /// Outer iterations (eps updates) at most.
  int max_outer = 40;
  /// L-BFGS iterations per outer iteration at most.
  int max_inner = 60;
  /// L-BFGS history length.
  int memory = 8;
  /// An inner loop stops when the relative energy decrease of a step is below this.
  double inner_tolerance = 1e-7;
  /// The outer loop stops (success) when no triangle is inverted and, unless
  /// stop_when_untangled, the relative energy change of an outer iteration is below this.
  double outer_tolerance = 1e-4;
  /// Stop at the first fold-free iterate (the least change from the input) instead of going on
  /// toward the energy's minimum.
  bool stop_when_untangled = true;
  /// Give up after this many outer iterations without fewer inverted triangles.
  int patience = 8;
  /// A triangle counts as inverted unless det J_t exceeds this (J from the scaled reference).
  double min_det = 1e-6;
  /// Work limit: triangle energy evaluations at most (0: none).
  long long max_evaluations = 0;
};

struct PlanarUntangleResult {
  bool untangled = false;         ///< no inverted triangle at the end
  bool boundary_tangled = false;  ///< not tried: the fixed boundary crosses itself or is inverted
  int inverted_before = 0;        ///< triangles with det J <= min_det at the start
  int inverted_after = 0;         ///< ... at the end
  int outer_iterations = 0;
  int inner_iterations = 0;
  long long evaluations = 0;   ///< triangle energy evaluations (the work measure)
  double min_det_after = 0.0;  ///< smallest det J at the end
};

/// Moves the free positions P[0, num_free) so that no triangle is inverted (counter-clockwise
/// positive). tris: corner indices into P (positions at or after num_free are fixed);
/// reference: one nondegenerate reference shape per triangle (see triangle_frame), same
/// orientation convention. P is modified in place; it holds the last iterate also when the
/// result says untangled = false. Throws AlgorithmError on invalid arguments.
PlanarUntangleResult untangle_planar(const PlanarUntangleOptions& options,
                                     const std::vector<std::array<int, 3>>& tris,
                                     const std::vector<Eigen::Matrix2d>& reference, int num_free,
                                     std::vector<Eigen::Vector2d>& P);

}  // namespace xparam
