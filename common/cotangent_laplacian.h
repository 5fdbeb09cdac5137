// Cotangent weights (clamped), the cotangent Laplacian and per-vertex mixed Voronoi areas of a
// triangle mesh. Safe on degenerate triangles: every weight is finite.
#pragma once

#include <Eigen/Dense>
#include <Eigen/Sparse>

namespace xparam {

struct CotangentOptions {
  /// Cotangents below this are raised to it. 0 drops the negative weights of obtuse angles
  /// (the Laplacian stays an M-matrix); use -max_cot to keep them.
  double min_cot = 0.0;
  /// Cotangents above this are lowered to it (angles near 0 and zero-area triangles).
  double max_cot = 1e5;
};

/// C  #F by 3: C(f, k) is the clamped cotangent of the angle at corner k of face f, i.e. of
/// the angle opposite the edge (F(f, k+1), F(f, k+2)). A corner with a zero-length incident
/// edge gets 0. V #V by 3, F #F by 3. Throws AlgorithmError if V has non-finite entries.
Eigen::MatrixXd cotangent_angles(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                 const CotangentOptions& options = CotangentOptions());

/// L  #V by #V symmetric: L(i, j) = (cot a_ij + cot b_ij) / 2 for every edge (i, j),
/// L(i, i) = -sum_j L(i, j) (negative semi-definite with min_cot >= 0). Rows of isolated
/// vertices are empty. Throws AlgorithmError on non-finite input.
Eigen::SparseMatrix<double> cotangent_laplacian(
    const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
    const CotangentOptions& options = CotangentOptions());

/// A  #V: mixed Voronoi area per vertex (Meyer et al. 2003): the Voronoi region inside
/// non-obtuse triangles, half / quarter of the triangle area at obtuse ones. Sums to the
/// surface area.
Eigen::VectorXd mixed_voronoi_areas(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

}  // namespace xparam
