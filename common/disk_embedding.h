// Embedding a triangulated disk in the plane with its boundary fixed (thesis eqs. 3.1, 3.3):
// every interior vertex is the weighted mean of its one-ring, sum_j w_ij (u_j - u_i) = 0, for
// given positive edge weights (mean-value weights for the initial embedding, reweighted ones for
// the stretch and mapping-error relaxation). With a convex boundary and positive weights the
// result has no folded triangles (Tutte, Floater 2003).
//
// The sparsity pattern of the system depends only on the mesh, so DiskSolver analyses it once
// and then only refactorises numerically (or reuses a previous factor as a preconditioner) for
// every new set of weights.
#pragma once

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseLU>
#include <memory>
#include <string>
#include <vector>

#include "common/mean_value_weights.h"

namespace xparam {

/// Positions on the unit circle for a boundary loop, by arc length. `points`: #L by 3 loop
/// vertex positions in loop order (the loop closes from the last back to the first).
/// `anchors`: (loop index, angle in radians) pairs with strictly increasing loop indices and
/// strictly increasing angles in [angle_0, angle_0 + 2 pi); between consecutive anchors (and
/// from the last back around to the first) the angle is linear in arc length. With one anchor
/// the whole loop is spread by arc length starting from it. Returns #L by 2, counter-clockwise
/// in loop order. Throws AlgorithmError for an empty loop, a zero-length loop or bad anchors.
Eigen::MatrixXd circle_by_arc_length(const Eigen::MatrixXd& points,
                                     const std::vector<std::pair<int, double>>& anchors);

/// How DiskSolver solves the interior system A u = b (A: #interior square, asymmetric: the
/// mean-value and reweighted weights are not symmetric).
enum class DiskSolverKind {
  /// Eigen SparseLU with COLAMD ordering: pattern analysed once, numeric LU every solve. Exact.
  kSparseLU,
  /// Restarted GMRES(20) warm-started from the current positions, right-preconditioned by the
  /// SparseLU factor of an earlier system; the factor is refreshed by the rule of
  /// `refresh_cost` / `refresh_iterations`, or when a solve fails. Converged to `tolerance`.
  /// (The default of embed and relax before kLdu / kGmresStaleLdu.)
  kGmresStaleLU,
  /// The same with BiCGSTAB (two preconditioner solves per step).
  kBiCGSTABStaleLU,
  /// GMRES preconditioned by a SimplicialLDLT (AMD) factor of the symmetric part (A + A^T)/2
  /// (a cheaper factor, but a poor preconditioner for these systems: many more steps).
  kGmresStaleLDLT,
  /// Exact: A = P^T L D U P without pivoting, P a minimum-degree (AMD) ordering of the
  /// (symmetric) pattern, supernodal, symbolic analysis once, numeric refactorisation every
  /// solve. No pivoting is needed: A (rows scaled to a unit diagonal, non-positive off-diagonal
  /// entries, row sums >= 0 and > 0 next to the boundary) is a nonsingular M-matrix, so
  /// Gaussian elimination in any symmetric order has positive pivots and keeps the rows
  /// diagonally dominant (bounded growth). L and U^T share the Cholesky pattern of the
  /// ordering, so the fill is that of a Cholesky factor, and the dense panels make both the
  /// factorization and the solves much faster than SparseLU's (COLAMD, row pivoting). Falls
  /// back to SparseLU if a pivot is not positive (round-off). The default of embed.
  kLdu,
  /// Restarted GMRES(20) like kGmresStaleLU, preconditioned by a stale kLdu factor (single
  /// precision with `single_precision_preconditioner`); the two coordinates' GMRES run in
  /// lockstep and share one pass over the factor per step. The default of relax.
  kGmresStaleLdu,
};

/// Parses "lu", "gmres-lu", "bicgstab-lu", "gmres-ldlt", "ldu", "gmres-ldu". Throws UsageError
/// otherwise.
DiskSolverKind disk_solver_kind_from_string(const std::string& name);
std::string to_string(DiskSolverKind kind);

struct DiskSolverOptions {
  DiskSolverKind kind = DiskSolverKind::kGmresStaleLdu;
  /// Relative residual |b - A u| / |b| at which an iterative solve stops (checked on the true
  /// residual).
  double tolerance = 1e-10;
  /// Iterative kinds: the cost of a refactorisation in preconditioner solves (measured: a
  /// SparseLU factorization of these systems costs 30-40 of its triangular solves at 4k-9k
  /// unknowns). The factor is refreshed when the last solve took more preconditioner solves
  /// than the average since the last refresh, this cost included. 0 (the default): 32 for the
  /// SparseLU and LDLT kinds; for kGmresStaleLdu the ratio of the factorization's to one
  /// solve's operation counts times `ldu_refresh_scale` (known after the symbolic analysis,
  /// so deterministic).
  double refresh_cost = 0;
  /// kGmresStaleLdu with refresh_cost 0: the refactorisation cost is this times the ratio of
  /// the factorization's operation count to one solve's (the dense panel updates run at
  /// several times the speed per operation of the memory-bound solves). 0.5: the least CPU
  /// time among 0.25, 0.5, 1 and 2 on the 111k-vertex subdivided cat pair (1 thread, 2 runs
  /// each: 8.6, 8.3, 9.3, 10.5 s).
  double ldu_refresh_scale = 0.5;
  /// Iterative kinds: refactorise anyway when a coordinate needed more steps than this.
  int refresh_iterations = 20;
  /// Iterative kinds: give up (refactorise, retry, then solve directly with LU) after this
  /// many steps.
  int max_iterations = 200;
  /// Iterative LU kinds: factor a single-precision copy of the matrix (the preconditioner only
  /// has to be close; the Krylov iteration in double precision reaches `tolerance`). About
  /// halves the factorization and triangular-solve times.
  bool single_precision_preconditioner = true;
};

/// Cumulative work counters.
struct DiskSolverStats {
  int solves = 0;
  int factorizations = 0;
  /// LDU kinds: nonzeros of L (strictly lower; U has as many), operation counts of one
  /// numeric factorization and of one solve.
  long long factor_nonzeros = 0;
  double factor_operations = 0, solve_operations = 0;
  int iterations = 0;  ///< Krylov steps over all solves and both coordinates
  int direct_fallbacks = 0;
  long long preconditioner_applications = 0;
  double factor_seconds = 0;
  double solve_seconds = 0;
};

class DiskSolver {
 public:
  /// Fixes the structure: `adjacency` the one-ring structure of the mesh (mesh_adjacency),
  /// `boundary` the vertices whose positions are prescribed (every other vertex is solved for;
  /// each must have at least one neighbour). Throws AlgorithmError on an empty or invalid set.
  DiskSolver(const EdgeWeights& adjacency, const std::vector<int>& boundary,
             const DiskSolverOptions& options = DiskSolverOptions());
  ~DiskSolver();
  DiskSolver(const DiskSolver&) = delete;
  DiskSolver& operator=(const DiskSolver&) = delete;

  /// Solves eq. 3.3 with `weights` (the same structure as `adjacency`; every weight of an
  /// interior row must be finite and > 0, else AlgorithmError "DiskSolver: non-positive weight
  /// ..."). uv: #V by 2; boundary rows are read, interior rows are the warm start on input and
  /// the solution on output. Throws AlgorithmError if the system cannot be solved.
  void solve(const EdgeWeights& weights, Eigen::MatrixXd& uv);

  const DiskSolverStats& stats() const { return stats_; }
  int num_interior() const { return static_cast<int>(interior_.size()); }

 private:
  void assemble(const EdgeWeights& weights, const Eigen::MatrixXd& uv);
  void factorize();
  bool iterate_bicgstab(int column, Eigen::VectorXd& x, int* steps);
  struct Gmres;
  void gmres_pair(Eigen::VectorXd* x, int* steps, bool* ok, const bool* active);
  void precondition_pair(const Eigen::VectorXd& r0, const Eigen::VectorXd& r1, Eigen::VectorXd& z0,
                         Eigen::VectorXd& z1);
  bool uses_ldlt() const { return options_.kind == DiskSolverKind::kGmresStaleLDLT; }
  bool uses_ldu() const {
    return options_.kind == DiskSolverKind::kLdu || options_.kind == DiskSolverKind::kGmresStaleLdu;
  }
  double refresh_cost() const;
  // Exact solve of both columns of b_ with a fresh factor (kSparseLU, kLdu).
  Eigen::MatrixXd direct_solve();
  Eigen::VectorXd precondition(const Eigen::VectorXd& r);

  DiskSolverOptions options_;
  int n_ = 0;
  std::vector<int> interior_;         // interior index -> vertex
  std::vector<int> row_of_;           // vertex -> interior index, -1 on the boundary
  std::vector<int> value_index_;      // directed edge -> index into A_.valuePtr(), -1 if j fixed
  std::vector<int> diag_index_;       // interior index -> index of the diagonal entry
  std::vector<int> transpose_index_;  // value index -> value index of the transposed entry
  Eigen::SparseMatrix<double> A_;     // column-major
  Eigen::SparseMatrix<double> S_;     // symmetric part (LDLT kind)
  Eigen::MatrixXd b_;                 // #interior by 2
  Eigen::MatrixXd gmres_V_[2], gmres_Z_[2];  // GMRES workspace per column
  std::unique_ptr<Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>>> lu_;
  // Single-precision copy and factor (the preconditioner of the iterative LU kinds).
  Eigen::SparseMatrix<float> Af_;
  std::unique_ptr<Eigen::SparseLU<Eigen::SparseMatrix<float>, Eigen::COLAMDOrdering<int>>> luf_;
  bool single_ = false;
  struct Ldlt;
  std::unique_ptr<Ldlt> ldlt_;
  struct Ldu;
  std::unique_ptr<Ldu> ldu_;
  bool analysed_ = false;
  bool have_factor_ = false;
  int last_steps_ = 0;  // preconditioner solves of the last solve (both columns)
  int last_worst_ = 0;  // steps of its slower column
  long long steps_since_refresh_ = 0;
  int solves_since_refresh_ = 0;
  DiskSolverStats stats_;
};

/// Signed-area check of a 2D triangulation, relative to each triangle's size: with
/// twice the signed area a and longest edge l, a triangle is degenerate when |a| <= 1e-14 l^2
/// (or l = 0) and flipped when a < -1e-14 l^2. uv: #V by 2, F: #F by 3 (counter-clockwise).
struct FlipCount {
  int flipped = 0;
  int degenerate = 0;
  int total() const { return flipped + degenerate; }
};
FlipCount count_flips(const Eigen::MatrixXd& uv, const Eigen::MatrixXi& F);

}  // namespace xparam
