#include "common/disk_embedding.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "common/errors.h"
#include "common/log.h"

namespace xparam {

struct DiskSolver::Ldlt {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> factor;
};

Eigen::MatrixXd circle_by_arc_length(const Eigen::MatrixXd& points,
                                     const std::vector<std::pair<int, double>>& anchors) {
  const int n = static_cast<int>(points.rows());
  if (n < 3) throw AlgorithmError("circle_by_arc_length: a loop needs at least 3 vertices");
  if (anchors.empty()) throw AlgorithmError("circle_by_arc_length: no anchor");
  const int start = anchors[0].first;
  if (start < 0 || start >= n) throw AlgorithmError("circle_by_arc_length: anchor out of range");
  // Arc length along the loop from the first anchor: s[m] at offset m (vertex (start+m) % n).
  std::vector<double> s(static_cast<size_t>(n) + 1, 0.0);
  for (int m = 0; m < n; ++m) {
    const int a = (start + m) % n, b = (start + m + 1) % n;
    s[static_cast<size_t>(m) + 1] =
        s[static_cast<size_t>(m)] + (points.row(b) - points.row(a)).norm();
  }
  const double total = s.back();
  if (!(total > 0) || !std::isfinite(total))
    throw AlgorithmError("circle_by_arc_length: the loop has zero or non-finite length");
  // Anchor offsets and angles, closed by the first anchor one turn later.
  std::vector<int> off;
  std::vector<double> ang;
  for (const auto& [idx, angle] : anchors) {
    if (idx < 0 || idx >= n) throw AlgorithmError("circle_by_arc_length: anchor out of range");
    off.push_back(((idx - start) % n + n) % n);
    ang.push_back(angle);
  }
  off.push_back(n);
  ang.push_back(anchors[0].second + 2 * M_PI);
  for (size_t k = 1; k < off.size(); ++k)
    if (off[k] <= off[k - 1] || !(ang[k] > ang[k - 1]) ||
        !(s[static_cast<size_t>(off[k])] > s[static_cast<size_t>(off[k - 1])]))
      throw AlgorithmError(
          "circle_by_arc_length: anchors must be in loop order with increasing angles "
          "and positive arc length between them");
  Eigen::MatrixXd uv(n, 2);
  size_t k = 0;
  for (int m = 0; m < n; ++m) {
    while (off[k + 1] <= m) ++k;
    const double s0 = s[static_cast<size_t>(off[k])], s1 = s[static_cast<size_t>(off[k + 1])];
    const double t = (s[static_cast<size_t>(m)] - s0) / (s1 - s0);
    const double theta = ang[k] + t * (ang[k + 1] - ang[k]);
    const int v = (start + m) % n;
    uv(v, 0) = std::cos(theta);
    uv(v, 1) = std::sin(theta);
  }
  return uv;
}

DiskSolverKind disk_solver_kind_from_string(const std::string& name) {
  if (name == "lu") return DiskSolverKind::kSparseLU;
  if (name == "gmres-lu") return DiskSolverKind::kGmresStaleLU;
  if (name == "bicgstab-lu") return DiskSolverKind::kBiCGSTABStaleLU;
  if (name == "gmres-ldlt") return DiskSolverKind::kGmresStaleLDLT;
  throw UsageError("unknown solver \"" + name + "\" (lu, gmres-lu, bicgstab-lu, gmres-ldlt)");
}

std::string to_string(DiskSolverKind kind) {
  switch (kind) {
    case DiskSolverKind::kSparseLU:
      return "lu";
    case DiskSolverKind::kGmresStaleLU:
      return "gmres-lu";
    case DiskSolverKind::kBiCGSTABStaleLU:
      return "bicgstab-lu";
    case DiskSolverKind::kGmresStaleLDLT:
      return "gmres-ldlt";
  }
  return "?";
}

DiskSolver::DiskSolver(const EdgeWeights& adjacency, const std::vector<int>& boundary,
                       const DiskSolverOptions& options)
    : options_(options), n_(adjacency.num_vertices()) {
  row_of_.assign(static_cast<size_t>(n_), 0);
  for (int b : boundary) {
    if (b < 0 || b >= n_) throw AlgorithmError("DiskSolver: boundary vertex out of range");
    row_of_[static_cast<size_t>(b)] = -1;
  }
  for (int i = 0; i < n_; ++i)
    if (row_of_[static_cast<size_t>(i)] == 0) {
      if (adjacency.offset[static_cast<size_t>(i)] == adjacency.offset[static_cast<size_t>(i) + 1])
        throw AlgorithmError("DiskSolver: interior vertex " + std::to_string(i) +
                             " has no neighbour");
      row_of_[static_cast<size_t>(i)] = static_cast<int>(interior_.size());
      interior_.push_back(i);
    }
  const int m = static_cast<int>(interior_.size());
  if (m == 0) return;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(adjacency.num_edges() + m));
  for (int r = 0; r < m; ++r) {
    const int i = interior_[static_cast<size_t>(r)];
    trip.emplace_back(r, r, 1.0);
    for (int e = adjacency.offset[static_cast<size_t>(i)];
         e < adjacency.offset[static_cast<size_t>(i) + 1]; ++e) {
      const int c = row_of_[static_cast<size_t>(adjacency.neighbor[static_cast<size_t>(e)])];
      if (c >= 0) trip.emplace_back(r, c, 1.0);
    }
  }
  A_.resize(m, m);
  A_.setFromTriplets(trip.begin(), trip.end());
  A_.makeCompressed();
  auto position = [&](int r, int c) {
    const int* inner = A_.innerIndexPtr();
    const int b = A_.outerIndexPtr()[c], e = A_.outerIndexPtr()[c + 1];
    const int* it = std::lower_bound(inner + b, inner + e, r);
    if (it == inner + e || *it != r) throw AlgorithmError("DiskSolver: pattern mismatch");
    return static_cast<int>(it - inner);
  };
  value_index_.assign(static_cast<size_t>(adjacency.num_edges()), -1);
  diag_index_.resize(static_cast<size_t>(m));
  for (int r = 0; r < m; ++r) {
    const int i = interior_[static_cast<size_t>(r)];
    diag_index_[static_cast<size_t>(r)] = position(r, r);
    for (int e = adjacency.offset[static_cast<size_t>(i)];
         e < adjacency.offset[static_cast<size_t>(i) + 1]; ++e) {
      const int c = row_of_[static_cast<size_t>(adjacency.neighbor[static_cast<size_t>(e)])];
      if (c >= 0) value_index_[static_cast<size_t>(e)] = position(r, c);
    }
  }
  if (uses_ldlt()) {
    transpose_index_.resize(static_cast<size_t>(A_.nonZeros()));
    for (int c = 0; c < m; ++c)
      for (int k = A_.outerIndexPtr()[c]; k < A_.outerIndexPtr()[c + 1]; ++k)
        transpose_index_[static_cast<size_t>(k)] = position(c, A_.innerIndexPtr()[k]);
    S_ = A_;
    ldlt_ = std::make_unique<Ldlt>();
  } else {
    single_ = options_.single_precision_preconditioner && options_.kind != DiskSolverKind::kSparseLU && !std::getenv("XPARAM_DOUBLE");
    if (single_) {
      Af_ = A_.cast<float>();
      luf_ = std::make_unique<
          Eigen::SparseLU<Eigen::SparseMatrix<float>, Eigen::COLAMDOrdering<int>>>();
    } else {
      lu_ = std::make_unique<
          Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>>>();
    }
  }
  b_.resize(m, 2);
}

DiskSolver::~DiskSolver() = default;

void DiskSolver::assemble(const EdgeWeights& w, const Eigen::MatrixXd& uv) {
  if (w.num_vertices() != n_ || w.num_edges() != static_cast<int>(value_index_.size()))
    throw AlgorithmError("DiskSolver: weights do not have the structure of the mesh");
  double* val = A_.valuePtr();
  std::fill(val, val + A_.nonZeros(), 0.0);
  b_.setZero();
  for (size_t r = 0; r < interior_.size(); ++r) {
    const int i = interior_[r];
    const int eb = w.offset[static_cast<size_t>(i)], ee = w.offset[static_cast<size_t>(i) + 1];
    double sum = 0;
    for (int e = eb; e < ee; ++e) {
      const double x = w.weight[static_cast<size_t>(e)];
      if (!(x > 0) || !std::isfinite(x))
        throw AlgorithmError("DiskSolver: non-positive or non-finite weight " + std::to_string(x) +
                             " on edge (" + std::to_string(i) + ", " +
                             std::to_string(w.neighbor[static_cast<size_t>(e)]) + ")");
      sum += x;
    }
    // Rows are scaled to sum 1 (the solution does not change; the diagonal becomes 1).
    val[diag_index_[r]] = 1.0;
    for (int e = eb; e < ee; ++e) {
      const double x = w.weight[static_cast<size_t>(e)] / sum;
      const int vi = value_index_[static_cast<size_t>(e)];
      if (vi >= 0) {
        val[vi] = -x;
      } else {
        const int j = w.neighbor[static_cast<size_t>(e)];
        b_(static_cast<Eigen::Index>(r), 0) += x * uv(j, 0);
        b_(static_cast<Eigen::Index>(r), 1) += x * uv(j, 1);
      }
    }
  }
}

void DiskSolver::factorize() {
  Stopwatch sw;
  if (uses_ldlt()) {
    const double* a = A_.valuePtr();
    double* s = S_.valuePtr();
    for (Eigen::Index k = 0; k < A_.nonZeros(); ++k)
      s[k] = 0.5 * (a[k] + a[transpose_index_[static_cast<size_t>(k)]]);
    if (!analysed_) ldlt_->factor.analyzePattern(S_);
    ldlt_->factor.factorize(S_);
    if (ldlt_->factor.info() != Eigen::Success)
      throw AlgorithmError("DiskSolver: LDLT factorization of the symmetric part failed");
  } else if (single_) {
    const double* a = A_.valuePtr();
    float* f = Af_.valuePtr();
    for (Eigen::Index k = 0; k < A_.nonZeros(); ++k) f[k] = static_cast<float>(a[k]);
    if (!analysed_) luf_->analyzePattern(Af_);
    luf_->factorize(Af_);
    if (luf_->info() != Eigen::Success)
      throw AlgorithmError("DiskSolver: sparse LU factorization failed: " +
                           luf_->lastErrorMessage());
  } else {
    if (!analysed_) lu_->analyzePattern(A_);
    lu_->factorize(A_);
    if (lu_->info() != Eigen::Success)
      throw AlgorithmError("DiskSolver: sparse LU factorization failed: " +
                           lu_->lastErrorMessage());
  }
  analysed_ = true;
  have_factor_ = true;
  steps_since_refresh_ = 0;
  solves_since_refresh_ = 0;
  last_steps_ = 0;
  last_worst_ = 0;
  ++stats_.factorizations;
  stats_.factor_seconds += sw.seconds();
}

Eigen::VectorXd DiskSolver::precondition(const Eigen::VectorXd& r) {
  ++stats_.preconditioner_applications;
  if (uses_ldlt()) return ldlt_->factor.solve(r);
  if (single_) {
    const Eigen::VectorXf rf = r.cast<float>();
    return luf_->solve(rf).cast<double>();
  }
  return lu_->solve(r);
}

bool DiskSolver::iterate(int column, Eigen::VectorXd& x, int* steps) {
  return options_.kind == DiskSolverKind::kBiCGSTABStaleLU ? iterate_bicgstab(column, x, steps)
                                                           : iterate_gmres(column, x, steps);
}

// Right-preconditioned restarted GMRES (the preconditioned directions are kept, so the update
// needs no extra preconditioner application), warm-started from x. One preconditioner
// application per step.
bool DiskSolver::iterate_gmres(int column, Eigen::VectorXd& x, int* steps) {
  const Eigen::VectorXd b = b_.col(column);
  const double bnorm = b.norm();
  *steps = 0;
  if (bnorm == 0) {
    x.setZero();
    return true;
  }
  const double tol = options_.tolerance * bnorm;
  const int m = 20;
  const Eigen::Index n = x.size();
  Eigen::MatrixXd V(n, m + 1), Z(n, m);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + 1, m);
  Eigen::VectorXd cs(m), sn(m), g(m + 1);
  while (*steps < options_.max_iterations) {
    Eigen::VectorXd r = b - A_ * x;
    const double beta = r.norm();
    if (beta <= tol) return x.allFinite();
    V.col(0) = r / beta;
    g.setZero();
    g[0] = beta;
    H.setZero();
    int j = 0;
    bool done = false;
    for (; j < m && *steps < options_.max_iterations; ++j) {
      ++*steps;
      Z.col(j) = precondition(V.col(j));
      Eigen::VectorXd w = A_ * Z.col(j);
      for (int i = 0; i <= j; ++i) {
        H(i, j) = w.dot(V.col(i));
        w -= H(i, j) * V.col(i);
      }
      const double hnext = w.norm();
      H(j + 1, j) = hnext;
      if (hnext > 0) V.col(j + 1) = w / hnext;
      for (int i = 0; i < j; ++i) {
        const double t = cs[i] * H(i, j) + sn[i] * H(i + 1, j);
        H(i + 1, j) = -sn[i] * H(i, j) + cs[i] * H(i + 1, j);
        H(i, j) = t;
      }
      const double d = std::hypot(H(j, j), H(j + 1, j));
      if (!(d > 0)) return false;
      cs[j] = H(j, j) / d;
      sn[j] = H(j + 1, j) / d;
      H(j, j) = d;
      H(j + 1, j) = 0;
      g[j + 1] = -sn[j] * g[j];
      g[j] = cs[j] * g[j];
      if (std::abs(g[j + 1]) <= tol || hnext == 0) {
        ++j;
        done = true;
        break;
      }
    }
    const Eigen::VectorXd y = H.topLeftCorner(j, j).triangularView<Eigen::Upper>().solve(g.head(j));
    x += Z.leftCols(j) * y;
    if (done) break;
  }
  return x.allFinite() && (b - A_ * x).norm() <= 10 * tol;
}

// Right-preconditioned BiCGSTAB on column `column` of b_, warm-started from x.
bool DiskSolver::iterate_bicgstab(int column, Eigen::VectorXd& x, int* steps) {
  const Eigen::VectorXd b = b_.col(column);
  const double bnorm = b.norm();
  *steps = 0;
  if (bnorm == 0) {
    x.setZero();
    return true;
  }
  const double tol = options_.tolerance * bnorm;
  Eigen::VectorXd r = b - A_ * x;
  if (r.norm() <= tol) return true;
  const Eigen::VectorXd r0 = r;
  double rho = 1, alpha = 1, omega = 1;
  Eigen::VectorXd v = Eigen::VectorXd::Zero(x.size()), p = v, y, z, s, t;
  for (int it = 0; it < options_.max_iterations; ++it) {
    ++*steps;
    const double rho_old = rho;
    rho = r0.dot(r);
    if (std::abs(rho) < 1e-300) return false;
    const double beta = (rho / rho_old) * (alpha / omega);
    p = r + beta * (p - omega * v);
    y = precondition(p);
    v = A_ * y;
    const double r0v = r0.dot(v);
    if (std::abs(r0v) < 1e-300) return false;
    alpha = rho / r0v;
    s = r - alpha * v;
    if (s.norm() <= tol) {
      x += alpha * y;
      break;
    }
    z = precondition(s);
    t = A_ * z;
    const double tt = t.squaredNorm();
    omega = tt > 0 ? t.dot(s) / tt : 0;
    x += alpha * y + omega * z;
    r = s - omega * t;
    if (r.norm() <= tol) break;
    if (omega == 0) return false;
  }
  // Accept only on the true residual.
  return x.allFinite() && (b - A_ * x).norm() <= 10 * tol;
}

void DiskSolver::solve(const EdgeWeights& weights, Eigen::MatrixXd& uv) {
  if (uv.rows() != n_ || uv.cols() != 2) throw AlgorithmError("DiskSolver: uv must be #V by 2");
  if (interior_.empty()) return;
  assemble(weights, uv);
  ++stats_.solves;
  Eigen::MatrixXd X;
  if (options_.kind == DiskSolverKind::kSparseLU) {
    factorize();
    Stopwatch sw;
    X = lu_->solve(b_);
    stats_.solve_seconds += sw.seconds();
  } else {
    // Refresh the factor when the last solve cost more steps than the average cost per solve
    // since the last refresh, counting the refresh itself as `refresh_cost` steps (this
    // minimises the average cost when the steps grow as the factor ages), or when a column
    // needed more than `refresh_iterations` steps.
    if (!have_factor_ || last_worst_ > options_.refresh_iterations ||
        (solves_since_refresh_ > 0 &&
         last_steps_ * solves_since_refresh_ > options_.refresh_cost + steps_since_refresh_))
      factorize();
    Stopwatch sw;
    X.resize(b_.rows(), 2);
    int worst = 0;
    const long long applications_before = stats_.preconditioner_applications;
    for (int c = 0; c < 2; ++c) {
      Eigen::VectorXd x(b_.rows());
      for (size_t r = 0; r < interior_.size(); ++r)
        x[static_cast<Eigen::Index>(r)] = uv(interior_[r], c);
      if (!x.allFinite()) x.setZero();
      const Eigen::VectorXd x0 = x;
      int steps = 0;
      bool ok = iterate(c, x, &steps);
      stats_.iterations += steps;
      if (!ok) {
        // The factor was too stale: refresh it (now an exact inverse) and retry from scratch.
        stats_.solve_seconds += sw.seconds();
        factorize();
        x = x0;
        int more = 0;
        ok = iterate(c, x, &more);
        stats_.iterations += more;
        steps = 0;
      }
      if (!ok) {
        // Last resort: an exact LU solve of this system.
        ++stats_.direct_fallbacks;
        Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> lu(A_);
        if (lu.info() != Eigen::Success)
          throw AlgorithmError("DiskSolver: the system could not be solved");
        x = lu.solve(Eigen::VectorXd(b_.col(c)));
      }
      worst = std::max(worst, steps);
      X.col(c) = x;
    }
    last_worst_ = worst;
    // Counted in preconditioner solves (BiCGSTAB needs two per step, GMRES one).
    last_steps_ = static_cast<int>(stats_.preconditioner_applications - applications_before);
    steps_since_refresh_ += last_steps_;
    ++solves_since_refresh_;
    stats_.solve_seconds += sw.seconds();
  }
  if (!X.allFinite()) throw AlgorithmError("DiskSolver: the solution is not finite");
  for (size_t r = 0; r < interior_.size(); ++r) {
    uv(interior_[r], 0) = X(static_cast<Eigen::Index>(r), 0);
    uv(interior_[r], 1) = X(static_cast<Eigen::Index>(r), 1);
  }
}

FlipCount count_flips(const Eigen::MatrixXd& uv, const Eigen::MatrixXi& F) {
  FlipCount c;
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector2d a = uv.row(F(f, 0)).transpose(), b = uv.row(F(f, 1)).transpose(),
                          d = uv.row(F(f, 2)).transpose();
    const Eigen::Vector2d e1 = b - a, e2 = d - a, e3 = d - b;
    const double area2 = e1.x() * e2.y() - e2.x() * e1.y();
    const double l2 = std::max({e1.squaredNorm(), e2.squaredNorm(), e3.squaredNorm()});
    const double eps = 1e-14 * l2;
    if (!(l2 > 0) || std::abs(area2) <= eps || !std::isfinite(area2))
      ++c.degenerate;
    else if (area2 < 0)
      ++c.flipped;
  }
  return c;
}

}  // namespace xparam
