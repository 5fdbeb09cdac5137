// Floater's mean-value edge weights (thesis eq. 3.2) and the compressed-row edge structure that
// holds per-directed-edge weights for the disk embedding and its reweighting (eqs. 3.6-3.8).
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace xparam {

/// Weights on the directed edges of a triangle mesh in compressed-row form: the neighbours of
/// vertex i are neighbor[offset[i] .. offset[i+1]-1], ascending; weight[e] is w_ij for the
/// directed edge e = (i, neighbor[e]). Row i is vertex i's one-ring.
struct EdgeWeights {
  std::vector<int> offset;     ///< #V+1 row starts
  std::vector<int> neighbor;   ///< #directed edges: the j of each directed edge (i, j)
  std::vector<double> weight;  ///< #directed edges: w_ij
  std::vector<int> reverse;    ///< #directed edges: index of (j, i)

  int num_vertices() const { return offset.empty() ? 0 : static_cast<int>(offset.size()) - 1; }
  int num_edges() const { return static_cast<int>(neighbor.size()); }
  /// Index of the directed edge (i, j), or -1 if i and j are not adjacent (binary search).
  int find(int i, int j) const;
};

/// The one-ring structure of a triangle mesh with `n` vertices (F: #F by 3), weights zero.
/// Throws AlgorithmError if a face index is out of range.
EdgeWeights mesh_adjacency(const Eigen::MatrixXi& F, int n);

/// Counters for the weights mean_value_weights had to repair.
struct MeanValueReport {
  int skipped_corners = 0;  ///< corners with a zero-length edge (no angle): no contribution
  int floored_weights = 0;  ///< weights that were zero, tiny or not finite: set to the floor
};

/// Mean-value weights w_ij = (tan(alpha_ij/2) + tan(beta_ij/2)) / |v_j - v_i| (Floater 2003),
/// alpha_ij and beta_ij the angles at v_i in the two triangles on edge (i, j) (one on a boundary
/// edge). V: #V by 2 or 3 positions (2: a planar embedding, for which the weights reproduce every
/// interior position exactly: linear precision); F: #F by 3. tan(x/2) is evaluated as
/// |a x b| / (|a||b| + a.b), stable for small angles; half-angle tangents are capped at 1e8
/// (angles within 2e-8 of pi). Every weight comes out positive: a weight below
/// `floor_ratio` times the largest weight of its row (or not finite) is set to that floor and
/// counted in `report`. Rows are NOT normalised.
EdgeWeights mean_value_weights(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                               MeanValueReport* report = nullptr, double floor_ratio = 1e-10);

/// Scales every row to sum 1 (eq. 3.6). Throws AlgorithmError if a row sum is not positive.
void normalize_rows(EdgeWeights& w);

}  // namespace xparam
