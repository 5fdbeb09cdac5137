#include "common/disk_embedding.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>

#include "common/errors.h"
#include "common/log.h"

namespace xparam {

struct DiskSolver::Ldlt {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> factor;
};

namespace {

// A = P^T L D U P for a square matrix with a symmetric sparsity pattern, without pivoting
// (see DiskSolverKind::kLdu for why that is safe here): P a minimum-degree (AMD) ordering of
// the pattern, L unit lower and U unit upper triangular with the same pattern (that of the
// Cholesky factor of the ordered pattern). Supernodal: consecutive columns of L with the same
// structure below their diagonal block (fundamental supernodes; on the part disks they hold
// 75-85% of the nonzeros, and most of the work) are stored as dense column-major panels (rows:
// the supernode's own columns, then its off-diagonal rows), one for L and one for U^T.
// analyze() does everything that depends only on the pattern (ordering, elimination tree,
// supernodes and their row lists, where every entry of A goes, the relative row indices of
// every update), so factorize() is purely numeric: right-looking, each panel is factorised
// densely, then its Schur complement update is scattered into the panels of the supernodes
// its off-diagonal rows belong to. The solves run a dense triangular solve per diagonal block
// and a dense product per off-diagonal block. T: the precision of the factor. Every loop runs
// in a fixed order, so results do not depend on anything but the input.
template <typename T>
class SupernodalLdu {
 public:
  void analyze(const Eigen::SparseMatrix<double>& A) {
    n_ = static_cast<int>(A.rows());
    const int* outer = A.outerIndexPtr();
    const int* inner = A.innerIndexPtr();
    Eigen::SparseMatrix<double> pattern = A;
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
    Eigen::AMDOrdering<int>()(pattern, perm);
    order_.assign(perm.indices().data(), perm.indices().data() + n_);
    std::vector<int> inv(static_cast<size_t>(n_));
    for (int k = 0; k < n_; ++k) inv[static_cast<size_t>(order_[static_cast<size_t>(k)])] = k;
    std::vector<int> transpose(static_cast<size_t>(A.nonZeros()), -1);
    for (int c = 0; c < n_; ++c)
      for (int p = outer[c]; p < outer[c + 1]; ++p) {
        const int r = inner[p];
        const int* it = std::lower_bound(inner + outer[r], inner + outer[r + 1], c);
        if (it == inner + outer[r + 1] || *it != c)
          throw AlgorithmError("DiskSolver: the system's pattern is not symmetric");
        transpose[static_cast<size_t>(p)] = static_cast<int>(it - inner);
      }
    // Entries above the diagonal per new column k: (new row i < k, index of A(i, k), index of
    // A(k, i)); the diagonal's index.
    std::vector<int> up_ptr(static_cast<size_t>(n_) + 1, 0), up_row;
    up_a_.clear();
    up_at_.clear();
    diag_.assign(static_cast<size_t>(n_), -1);
    for (int k = 0; k < n_; ++k) {
      const int c = order_[static_cast<size_t>(k)];
      for (int p = outer[c]; p < outer[c + 1]; ++p) {
        const int i = inv[static_cast<size_t>(inner[p])];
        if (i == k) {
          diag_[static_cast<size_t>(k)] = p;
        } else if (i < k) {
          up_row.push_back(i);
          up_a_.push_back(p);
          up_at_.push_back(transpose[static_cast<size_t>(p)]);
        }
      }
      up_ptr[static_cast<size_t>(k) + 1] = static_cast<int>(up_row.size());
      if (diag_[static_cast<size_t>(k)] < 0)
        throw AlgorithmError("DiskSolver: the system has a structurally zero diagonal entry");
    }
    // Elimination tree and column counts.
    std::vector<int> parent(static_cast<size_t>(n_), -1), tags(static_cast<size_t>(n_), -1);
    std::vector<int> count(static_cast<size_t>(n_), 0);
    for (int k = 0; k < n_; ++k) {
      tags[static_cast<size_t>(k)] = k;
      for (int q = up_ptr[static_cast<size_t>(k)]; q < up_ptr[static_cast<size_t>(k) + 1]; ++q)
        for (int i = up_row[static_cast<size_t>(q)]; tags[static_cast<size_t>(i)] != k;
             i = parent[static_cast<size_t>(i)]) {
          if (parent[static_cast<size_t>(i)] == -1) parent[static_cast<size_t>(i)] = k;
          ++count[static_cast<size_t>(i)];
          tags[static_cast<size_t>(i)] = k;
        }
    }
    // Fundamental supernodes: column j + 1 joins j's when it is j's parent and its structure is
    // j's minus itself (equal counts imply equal structures).
    sn_first_.assign(1, 0);
    for (int j = 1; j < n_; ++j)
      if (!(parent[static_cast<size_t>(j) - 1] == j &&
            count[static_cast<size_t>(j)] == count[static_cast<size_t>(j) - 1] - 1))
        sn_first_.push_back(j);
    sn_first_.push_back(n_);
    ns_ = static_cast<int>(sn_first_.size()) - 1;
    std::vector<int> snode_of(static_cast<size_t>(n_));
    for (int s = 0; s < ns_; ++s)
      for (int j = sn_first_[static_cast<size_t>(s)]; j < sn_first_[static_cast<size_t>(s) + 1];
           ++j)
        snode_of[static_cast<size_t>(j)] = s;
    // Row structure of each supernode: its own columns, then the off-diagonal rows of its last
    // column (found as the rows k whose reach in the elimination tree contains that column).
    sn_row_ptr_.assign(static_cast<size_t>(ns_) + 1, 0);
    for (int s = 0; s < ns_; ++s) {
      const int f = sn_first_[static_cast<size_t>(s)], l = sn_first_[static_cast<size_t>(s) + 1];
      sn_row_ptr_[static_cast<size_t>(s) + 1] =
          sn_row_ptr_[static_cast<size_t>(s)] + (l - f) + count[static_cast<size_t>(l) - 1];
    }
    sn_rows_.assign(static_cast<size_t>(sn_row_ptr_.back()), 0);
    std::vector<int> fill(static_cast<size_t>(ns_));
    for (int s = 0; s < ns_; ++s) {
      const int f = sn_first_[static_cast<size_t>(s)], l = sn_first_[static_cast<size_t>(s) + 1];
      int* R = sn_rows_.data() + sn_row_ptr_[static_cast<size_t>(s)];
      for (int j = f; j < l; ++j) R[j - f] = j;
      fill[static_cast<size_t>(s)] = sn_row_ptr_[static_cast<size_t>(s)] + (l - f);
    }
    std::fill(tags.begin(), tags.end(), -1);
    for (int k = 0; k < n_; ++k) {
      tags[static_cast<size_t>(k)] = k;
      for (int q = up_ptr[static_cast<size_t>(k)]; q < up_ptr[static_cast<size_t>(k) + 1]; ++q)
        for (int i = up_row[static_cast<size_t>(q)]; tags[static_cast<size_t>(i)] != k;
             i = parent[static_cast<size_t>(i)]) {
          tags[static_cast<size_t>(i)] = k;
          const int s = snode_of[static_cast<size_t>(i)];
          // Row k of column i, i in supernode s: an off-diagonal row of s when k is beyond s.
          if (i == sn_first_[static_cast<size_t>(s) + 1] - 1)
            sn_rows_[static_cast<size_t>(fill[static_cast<size_t>(s)]++)] = k;
        }
    }
    // (Rows arrive in increasing k, so each list is sorted.)
    panel_ptr_.assign(static_cast<size_t>(ns_) + 1, 0);
    for (int s = 0; s < ns_; ++s)
      panel_ptr_[static_cast<size_t>(s) + 1] =
          panel_ptr_[static_cast<size_t>(s)] + static_cast<size_t>(rows(s)) * width(s);
    // Where each entry of A goes: A(i, k), i < k, is U(i, k) = U^T(k, i) and A(k, i) is L(k, i):
    // both at row k of column i's panel.
    auto local_row = [&](int s, int r) {
      const int* R = sn_rows_.data() + sn_row_ptr_[static_cast<size_t>(s)];
      const int* e = R + rows(s);
      const int* it = std::lower_bound(R, e, r);
      if (it == e || *it != r) throw AlgorithmError("DiskSolver: supernode structure mismatch");
      return static_cast<int>(it - R);
    };
    asm_pos_.resize(up_row.size());
    for (int k = 0; k < n_; ++k)
      for (int q = up_ptr[static_cast<size_t>(k)]; q < up_ptr[static_cast<size_t>(k) + 1]; ++q) {
        const int i = up_row[static_cast<size_t>(q)];
        const int s = snode_of[static_cast<size_t>(i)];
        asm_pos_[static_cast<size_t>(q)] =
            panel_ptr_[static_cast<size_t>(s)] +
            static_cast<size_t>(i - sn_first_[static_cast<size_t>(s)]) * rows(s) + local_row(s, k);
      }
    diag_pos_.resize(static_cast<size_t>(n_));
    for (int k = 0; k < n_; ++k) {
      const int s = snode_of[static_cast<size_t>(k)];
      const int c = k - sn_first_[static_cast<size_t>(s)];
      diag_pos_[static_cast<size_t>(k)] =
          panel_ptr_[static_cast<size_t>(s)] + static_cast<size_t>(c) * rows(s) + c;
    }
    // Updates: the off-diagonal rows of s in runs by the supernode t they belong to; for each
    // run, the positions in t's row list of s's rows from the run's start on.
    run_ptr_.assign(static_cast<size_t>(ns_) + 1, 0);
    runs_.clear();
    rel_.clear();
    flops_factor_ = 0;
    size_t max_rows = 1;
    for (int s = 0; s < ns_; ++s) {
      const int w = width(s), nr = rows(s);
      max_rows = std::max(max_rows, static_cast<size_t>(nr));
      const int* R = sn_rows_.data() + sn_row_ptr_[static_cast<size_t>(s)];
      // Dense panel factorization: per pivot c, scaling and the update of the later columns.
      for (int c = 0; c < w; ++c) flops_factor_ += 2.0 * (nr - c) + 4.0 * (w - c - 1) * (nr - c);
      for (int m0 = w; m0 < nr;) {
        const int t = snode_of[static_cast<size_t>(R[m0])];
        int m1 = m0;
        while (m1 < nr && snode_of[static_cast<size_t>(R[m1])] == t) ++m1;
        Run run{t, m0, m1, rel_.size()};
        const int* Rt = sn_rows_.data() + sn_row_ptr_[static_cast<size_t>(t)];
        int pos = 0;
        for (int m = m0; m < nr; ++m) {
          while (Rt[pos] != R[m]) {
            ++pos;
            if (pos >= rows(t)) throw AlgorithmError("DiskSolver: supernode update mismatch");
          }
          rel_.push_back(pos);
        }
        runs_.push_back(run);
        for (int m = m0; m < m1; ++m) flops_factor_ += 4.0 * w * (nr - m);
        m0 = m1;
      }
      run_ptr_[static_cast<size_t>(s) + 1] = static_cast<int>(runs_.size());
    }
    Lx_.assign(panel_ptr_.back(), T(0));
    Ux_.assign(panel_ptr_.back(), T(0));
    d_.assign(static_cast<size_t>(n_), T(0));
    w_.assign(2 * static_cast<size_t>(n_), T(0));
    tmp_.assign(2 * max_rows, T(0));
    nnz_ = 0;
    for (int j = 0; j < n_; ++j) nnz_ += count[static_cast<size_t>(j)];
  }

  bool factorize(const double* a) {
    std::fill(Lx_.begin(), Lx_.end(), T(0));
    std::fill(Ux_.begin(), Ux_.end(), T(0));
    for (size_t q = 0; q < asm_pos_.size(); ++q) {
      Lx_[asm_pos_[q]] = static_cast<T>(a[up_at_[q]]);
      Ux_[asm_pos_[q]] = static_cast<T>(a[up_a_[q]]);
    }
    for (int k = 0; k < n_; ++k)
      Lx_[diag_pos_[static_cast<size_t>(k)]] = static_cast<T>(a[diag_[static_cast<size_t>(k)]]);
    T* tl = tmp_.data();
    T* tu = tl + tmp_.size() / 2;
    std::vector<T> cl, cu;
    for (int s = 0; s < ns_; ++s) {
      const int f = sn_first_[static_cast<size_t>(s)];
      const int w = width(s), nr = rows(s);
      T* L = Lx_.data() + panel_ptr_[static_cast<size_t>(s)];
      T* U = Ux_.data() + panel_ptr_[static_cast<size_t>(s)];
      // Dense LDU of the panel (all its rows).
      for (int c = 0; c < w; ++c) {
        T* Lc = L + static_cast<size_t>(c) * nr;
        T* Uc = U + static_cast<size_t>(c) * nr;
        const T d = Lc[c];
        if (!(d > T(0)) || !std::isfinite(static_cast<double>(d))) return false;
        d_[static_cast<size_t>(f + c)] = d;
        const T inv = T(1) / d;
        for (int r = c + 1; r < nr; ++r) {
          Lc[r] *= inv;
          Uc[r] *= inv;
        }
        for (int c2 = c + 1; c2 < w; ++c2) {
          T* L2 = L + static_cast<size_t>(c2) * nr;
          T* U2 = U + static_cast<size_t>(c2) * nr;
          const T u = Uc[c2] * d, l = Lc[c2] * d;
          for (int r = c2; r < nr; ++r) {
            L2[r] -= Lc[r] * u;
            U2[r] -= Uc[r] * l;
          }
        }
      }
      // Schur complement updates of the later supernodes.
      const T* D = d_.data() + f;
      cl.resize(static_cast<size_t>(w));
      cu.resize(static_cast<size_t>(w));
      for (int q = run_ptr_[static_cast<size_t>(s)]; q < run_ptr_[static_cast<size_t>(s) + 1];
           ++q) {
        const Run& run = runs_[static_cast<size_t>(q)];
        const int t = run.target;
        const int ft = sn_first_[static_cast<size_t>(t)], nrt = rows(t);
        const int* R = sn_rows_.data() + sn_row_ptr_[static_cast<size_t>(s)];
        const int* rel = rel_.data() + run.rel;
        T* Lt = Lx_.data() + panel_ptr_[static_cast<size_t>(t)];
        T* Ut = Ux_.data() + panel_ptr_[static_cast<size_t>(t)];
        for (int mk = run.begin; mk < run.end; ++mk) {
          // Column R[mk] of t: L(m, .) D U(., R[mk]) and U^T(m, .) D L(R[mk], .) for the rows
          // m >= mk of s.
          for (int c = 0; c < w; ++c) {
            cu[static_cast<size_t>(c)] = D[c] * U[static_cast<size_t>(c) * nr + mk];
            cl[static_cast<size_t>(c)] = D[c] * L[static_cast<size_t>(c) * nr + mk];
          }
          const int len = nr - mk;
          for (int m = 0; m < len; ++m) {
            tl[m] = 0;
            tu[m] = 0;
          }
          for (int c = 0; c < w; ++c) {
            const T* Lc = L + static_cast<size_t>(c) * nr + mk;
            const T* Uc = U + static_cast<size_t>(c) * nr + mk;
            const T a1 = cu[static_cast<size_t>(c)], a2 = cl[static_cast<size_t>(c)];
            for (int m = 0; m < len; ++m) {
              tl[m] += Lc[m] * a1;
              tu[m] += Uc[m] * a2;
            }
          }
          const size_t col = static_cast<size_t>(R[mk] - ft) * nrt;
          T* Ltc = Lt + col;
          T* Utc = Ut + col;
          const int* rk = rel + (mk - run.begin);
          for (int m = 0; m < len; ++m) {
            Ltc[rk[m]] -= tl[m];
            Utc[rk[m]] -= tu[m];
          }
        }
      }
    }
    return true;
  }

  // x <- A^-1 x.
  void solve(Eigen::VectorXd& x) const {
    Eigen::VectorXd* xs[2] = {&x, nullptr};
    solve_columns<1>(xs);
  }
  // x0 <- A^-1 x0 and x1 <- A^-1 x1 in one pass over the factor (each column gets exactly the
  // operations of solve(), so the results are the same as two single solves).
  void solve(Eigen::VectorXd& x0, Eigen::VectorXd& x1) const {
    Eigen::VectorXd* xs[2] = {&x0, &x1};
    solve_columns<2>(xs);
  }

  long long nonzeros() const { return nnz_; }
  double factor_operations() const { return flops_factor_; }
  double solve_operations() const {
    return 4.0 * static_cast<double>(panel_ptr_.empty() ? 0 : panel_ptr_.back()) + 3.0 * n_;
  }

  // Sum of a[r] b[r] in eight interleaved partial sums (a fixed order, so deterministic; one
  // running sum would keep the compiler from vectorising the loop).
  static T dot(const T* a, const T* b, int len) {
    T acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    int r = 0;
    for (; r + 8 <= len; r += 8)
      for (int k = 0; k < 8; ++k) acc[k] += a[r + k] * b[r + k];
    for (; r < len; ++r) acc[0] += a[r] * b[r];
    return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
  }
  int supernodes() const { return ns_; }

 private:
  template <int K>
  void solve_columns(Eigen::VectorXd* const* xs) const {
    T* w[K];
    T* tmp[K];
    for (int q = 0; q < K; ++q) {
      w[q] = w_.data() + static_cast<size_t>(q) * n_;
      tmp[q] = tmp_.data() + static_cast<size_t>(q) * (tmp_.size() / 2);
      const Eigen::VectorXd& x = *xs[q];
      for (int i = 0; i < n_; ++i) w[q][i] = static_cast<T>(x[order_[static_cast<size_t>(i)]]);
    }
    // Forward: L unit lower triangular, panel by panel.
    for (int s = 0; s < ns_; ++s) {
      const int f = sn_first_[static_cast<size_t>(s)], wd = width(s), nr = rows(s);
      const T* L = Lx_.data() + panel_ptr_[static_cast<size_t>(s)];
      const int* R = sn_rows_.data() + sn_row_ptr_[static_cast<size_t>(s)];
      for (int c = 0; c < wd; ++c) {
        const T* Lc = L + static_cast<size_t>(c) * nr;
        for (int q = 0; q < K; ++q) {
          const T xc = w[q][f + c];
          T* wf = w[q] + f;
          for (int r = c + 1; r < wd; ++r) wf[r] -= Lc[r] * xc;
        }
      }
      const int off = nr - wd;
      if (off == 0) continue;
      for (int q = 0; q < K; ++q) std::fill(tmp[q], tmp[q] + off, T(0));
      for (int c = 0; c < wd; ++c) {
        const T* Lc = L + static_cast<size_t>(c) * nr + wd;
        for (int q = 0; q < K; ++q) {
          const T xc = w[q][f + c];
          T* t = tmp[q];
          for (int r = 0; r < off; ++r) t[r] += Lc[r] * xc;
        }
      }
      for (int q = 0; q < K; ++q)
        for (int r = 0; r < off; ++r) w[q][R[wd + r]] -= tmp[q][r];
    }
    for (int q = 0; q < K; ++q)
      for (int j = 0; j < n_; ++j) w[q][j] /= d_[static_cast<size_t>(j)];
    // Backward: U unit upper triangular (U(c, r) = U^T(r, c), the panels' columns).
    for (int s = ns_ - 1; s >= 0; --s) {
      const int f = sn_first_[static_cast<size_t>(s)], wd = width(s), nr = rows(s);
      const T* U = Ux_.data() + panel_ptr_[static_cast<size_t>(s)];
      const int* R = sn_rows_.data() + sn_row_ptr_[static_cast<size_t>(s)];
      const int off = nr - wd;
      if (off > 0) {
        for (int q = 0; q < K; ++q)
          for (int r = 0; r < off; ++r) tmp[q][r] = w[q][R[wd + r]];
        for (int c = 0; c < wd; ++c) {
          const T* Uc = U + static_cast<size_t>(c) * nr + wd;
          for (int q = 0; q < K; ++q) w[q][f + c] -= dot(Uc, tmp[q], off);
        }
      }
      for (int c = wd - 1; c >= 0; --c) {
        const T* Uc = U + static_cast<size_t>(c) * nr;
        for (int q = 0; q < K; ++q) {
          T acc = 0;
          for (int c2 = c + 1; c2 < wd; ++c2) acc += Uc[c2] * w[q][f + c2];
          w[q][f + c] -= acc;
        }
      }
    }
    for (int q = 0; q < K; ++q) {
      Eigen::VectorXd& x = *xs[q];
      for (int i = 0; i < n_; ++i) x[order_[static_cast<size_t>(i)]] = static_cast<double>(w[q][i]);
    }
  }

  struct Run {
    int target, begin, end;  // supernode t; positions [begin, end) of s's rows in t's columns
    size_t rel;              // offset in rel_ of the positions in t of s's rows from begin on
  };
  int width(int s) const {
    return sn_first_[static_cast<size_t>(s) + 1] - sn_first_[static_cast<size_t>(s)];
  }
  int rows(int s) const {
    return sn_row_ptr_[static_cast<size_t>(s) + 1] - sn_row_ptr_[static_cast<size_t>(s)];
  }

  int n_ = 0, ns_ = 0;
  std::vector<int> order_, diag_, up_a_, up_at_;
  std::vector<size_t> asm_pos_, diag_pos_, panel_ptr_;
  std::vector<int> sn_first_, sn_row_ptr_, sn_rows_, run_ptr_, rel_;
  std::vector<Run> runs_;
  std::vector<T> Lx_, Ux_, d_;
  mutable std::vector<T> w_, tmp_;
  double flops_factor_ = 0;
  long long nnz_ = 0;
};

}  // namespace

struct DiskSolver::Ldu {
  SupernodalLdu<double> d;
  SupernodalLdu<float> f;
  bool single = false;
  // After a non-positive pivot: SparseLU (double) from then on.
  bool failed = false;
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
  if (name == "ldu") return DiskSolverKind::kLdu;
  if (name == "gmres-ldu") return DiskSolverKind::kGmresStaleLdu;
  throw UsageError("unknown solver \"" + name +
                   "\" (lu, gmres-lu, bicgstab-lu, gmres-ldlt, ldu, gmres-ldu)");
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
    case DiskSolverKind::kLdu:
      return "ldu";
    case DiskSolverKind::kGmresStaleLdu:
      return "gmres-ldu";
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
  } else if (uses_ldu()) {
    ldu_ = std::make_unique<Ldu>();
    ldu_->single =
        options_.single_precision_preconditioner && options_.kind == DiskSolverKind::kGmresStaleLdu;
    Stopwatch sw;
    if (ldu_->single) {
      ldu_->f.analyze(A_);
      stats_.factor_nonzeros = ldu_->f.nonzeros();
      stats_.factor_operations = ldu_->f.factor_operations();
      stats_.solve_operations = ldu_->f.solve_operations();
    } else {
      ldu_->d.analyze(A_);
      stats_.factor_nonzeros = ldu_->d.nonzeros();
      stats_.factor_operations = ldu_->d.factor_operations();
      stats_.solve_operations = ldu_->d.solve_operations();
    }
    stats_.factor_seconds += sw.seconds();
  } else {
    single_ =
        options_.single_precision_preconditioner && options_.kind != DiskSolverKind::kSparseLU;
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
  bool factored = false;
  if (uses_ldu() && !ldu_->failed) {
    factored = ldu_->single ? ldu_->f.factorize(A_.valuePtr()) : ldu_->d.factorize(A_.valuePtr());
    if (!factored) {
      // Round-off on a nearly singular system: exact SparseLU with pivoting from now on.
      log_verbose("DiskSolver: LDU pivot not positive; using SparseLU");
      ldu_->failed = true;
      lu_ = std::make_unique<
          Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>>>();
      analysed_ = false;
    }
  }
  if (factored) {
    // The LDU factor is ready.
  } else if (uses_ldlt()) {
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
  if (uses_ldu() && !ldu_->failed) {
    Eigen::VectorXd x = r;
    if (ldu_->single)
      ldu_->f.solve(x);
    else
      ldu_->d.solve(x);
    return x;
  }
  if (uses_ldlt()) return ldlt_->factor.solve(r);
  if (single_) {
    const Eigen::VectorXf rf = r.cast<float>();
    return luf_->solve(rf).cast<double>();
  }
  return lu_->solve(r);
}

void DiskSolver::precondition_pair(const Eigen::VectorXd& r0, const Eigen::VectorXd& r1,
                                   Eigen::VectorXd& z0, Eigen::VectorXd& z1) {
  if (uses_ldu() && !ldu_->failed) {
    stats_.preconditioner_applications += 2;
    z0 = r0;
    z1 = r1;
    if (ldu_->single)
      ldu_->f.solve(z0, z1);
    else
      ldu_->d.solve(z0, z1);
    return;
  }
  z0 = precondition(r0);
  z1 = precondition(r1);
}

// One column's right-preconditioned restarted GMRES(20) (the preconditioned directions are
// kept, so the update needs no extra preconditioner application), warm-started from x; one
// preconditioner application per step. A state machine so that the two columns can run in
// lockstep and share each step's preconditioner pass (gmres_pair).
struct DiskSolver::Gmres {
  static constexpr int m = 20;
  enum State { kStart, kNeedPreconditioner, kDone };
  Eigen::VectorXd* x = nullptr;
  Eigen::VectorXd b;
  Eigen::MatrixXd* V = nullptr;
  Eigen::MatrixXd* Z = nullptr;
  Eigen::MatrixXd H;
  Eigen::VectorXd cs, sn, g;
  double tol = 0;
  int j = 0, steps = 0, max_steps = 0;
  State state = kStart;
  bool ok = false;
  const Eigen::SparseMatrix<double>* A = nullptr;

  void finish_checked() {
    ok = x->allFinite() && (b - *A * *x).norm() <= 10 * tol;
    state = kDone;
  }
  void update_x() {
    if (j == 0) return;
    const Eigen::VectorXd y = H.topLeftCorner(j, j).triangularView<Eigen::Upper>().solve(g.head(j));
    *x += Z->leftCols(j) * y;
  }
  // From kStart: a restart (or the end); leaves kNeedPreconditioner or kDone.
  void start() {
    if (steps >= max_steps) {
      finish_checked();
      return;
    }
    const Eigen::VectorXd r = b - *A * *x;
    const double beta = r.norm();
    if (beta <= tol) {
      ok = x->allFinite();
      state = kDone;
      return;
    }
    V->col(0) = r / beta;
    g.setZero();
    g[0] = beta;
    H.setZero();
    j = 0;
    state = kNeedPreconditioner;
  }
  // After Z.col(j) = M^-1 V.col(j): the rest of step j.
  void step() {
    ++steps;
    Eigen::VectorXd w = *A * Z->col(j);
    for (int i = 0; i <= j; ++i) {
      H(i, j) = w.dot(V->col(i));
      w -= H(i, j) * V->col(i);
    }
    const double hnext = w.norm();
    H(j + 1, j) = hnext;
    if (hnext > 0) V->col(j + 1) = w / hnext;
    for (int i = 0; i < j; ++i) {
      const double t = cs[i] * H(i, j) + sn[i] * H(i + 1, j);
      H(i + 1, j) = -sn[i] * H(i, j) + cs[i] * H(i + 1, j);
      H(i, j) = t;
    }
    const double d = std::hypot(H(j, j), H(j + 1, j));
    if (!(d > 0)) {
      ok = false;
      state = kDone;
      return;
    }
    cs[j] = H(j, j) / d;
    sn[j] = H(j + 1, j) / d;
    H(j, j) = d;
    H(j + 1, j) = 0;
    g[j + 1] = -sn[j] * g[j];
    g[j] = cs[j] * g[j];
    ++j;
    if (std::abs(g[j]) <= tol || hnext == 0) {
      update_x();
      finish_checked();
    } else if (j == m || steps >= max_steps) {
      update_x();
      state = kStart;
      start();
    } else {
      state = kNeedPreconditioner;
    }
  }
};

// GMRES on the columns c with active[c] of b_, x[c] the warm starts and results; the two run
// in lockstep, each step's two preconditioner solves in one pass over the factor. Each column
// does exactly what it would do alone.
void DiskSolver::gmres_pair(Eigen::VectorXd* x, int* steps, bool* ok, const bool* active) {
  Gmres gm[2];
  bool running[2] = {false, false};
  for (int c = 0; c < 2; ++c) {
    steps[c] = 0;
    ok[c] = true;
    if (!active[c]) continue;
    Gmres& G = gm[c];
    G.x = &x[c];
    G.b = b_.col(c);
    const double bnorm = G.b.norm();
    if (bnorm == 0) {
      x[c].setZero();
      continue;
    }
    if (gmres_V_[c].rows() != x[c].size()) {
      gmres_V_[c].resize(x[c].size(), Gmres::m + 1);
      gmres_Z_[c].resize(x[c].size(), Gmres::m);
    }
    G.V = &gmres_V_[c];
    G.Z = &gmres_Z_[c];
    G.H = Eigen::MatrixXd::Zero(Gmres::m + 1, Gmres::m);
    G.cs.resize(Gmres::m);
    G.sn.resize(Gmres::m);
    G.g.resize(Gmres::m + 1);
    G.tol = options_.tolerance * bnorm;
    G.max_steps = options_.max_iterations;
    G.A = &A_;
    G.start();
    running[c] = true;
  }
  for (;;) {
    const bool need0 = running[0] && gm[0].state == Gmres::kNeedPreconditioner;
    const bool need1 = running[1] && gm[1].state == Gmres::kNeedPreconditioner;
    if (!need0 && !need1) break;
    if (need0 && need1) {
      Eigen::VectorXd z0, z1;
      precondition_pair(gm[0].V->col(gm[0].j), gm[1].V->col(gm[1].j), z0, z1);
      gm[0].Z->col(gm[0].j) = z0;
      gm[1].Z->col(gm[1].j) = z1;
    } else {
      Gmres& G = gm[need0 ? 0 : 1];
      G.Z->col(G.j) = precondition(G.V->col(G.j));
    }
    if (need0) gm[0].step();
    if (need1) gm[1].step();
  }
  for (int c = 0; c < 2; ++c)
    if (running[c]) {
      steps[c] = gm[c].steps;
      ok[c] = gm[c].ok;
    }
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
  if (options_.kind == DiskSolverKind::kSparseLU || options_.kind == DiskSolverKind::kLdu) {
    X = direct_solve();
  } else {
    // Refresh the factor when the last solve cost more steps than the average cost per solve
    // since the last refresh, counting the refresh itself as `refresh_cost` steps (this
    // minimises the average cost when the steps grow as the factor ages), or when a column
    // needed more than `refresh_iterations` steps.
    if (!have_factor_ || last_worst_ > options_.refresh_iterations ||
        (solves_since_refresh_ > 0 &&
         last_steps_ * solves_since_refresh_ > refresh_cost() + steps_since_refresh_))
      factorize();
    Stopwatch sw;
    X.resize(b_.rows(), 2);
    int worst = 0;
    const long long applications_before = stats_.preconditioner_applications;
    if (options_.kind != DiskSolverKind::kBiCGSTABStaleLU) {
      Eigen::VectorXd x[2], x0[2];
      for (int c = 0; c < 2; ++c) {
        x[c].resize(b_.rows());
        for (size_t r = 0; r < interior_.size(); ++r)
          x[c][static_cast<Eigen::Index>(r)] = uv(interior_[r], c);
        if (!x[c].allFinite()) x[c].setZero();
        x0[c] = x[c];
      }
      int steps[2];
      bool ok[2];
      const bool both[2] = {true, true};
      gmres_pair(x, steps, ok, both);
      stats_.iterations += steps[0] + steps[1];
      if (!ok[0] || !ok[1]) {
        // The factor was too stale: refresh it (now an exact inverse) and retry from scratch.
        stats_.solve_seconds += sw.seconds();
        factorize();
        const bool retry[2] = {!ok[0], !ok[1]};
        for (int c = 0; c < 2; ++c)
          if (retry[c]) x[c] = x0[c];
        int more[2];
        bool ok2[2];
        gmres_pair(x, more, ok2, retry);
        for (int c = 0; c < 2; ++c)
          if (retry[c]) {
            stats_.iterations += more[c];
            steps[c] = 0;
            ok[c] = ok2[c];
          }
      }
      for (int c = 0; c < 2; ++c) {
        if (!ok[c]) {
          // Last resort: an exact LU solve of this system.
          ++stats_.direct_fallbacks;
          Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> lu(A_);
          if (lu.info() != Eigen::Success)
            throw AlgorithmError("DiskSolver: the system could not be solved");
          x[c] = lu.solve(Eigen::VectorXd(b_.col(c)));
        }
        worst = std::max(worst, steps[c]);
        X.col(c) = x[c];
      }
    } else {
      for (int c = 0; c < 2; ++c) {
        Eigen::VectorXd x(b_.rows());
        for (size_t r = 0; r < interior_.size(); ++r)
          x[static_cast<Eigen::Index>(r)] = uv(interior_[r], c);
        if (!x.allFinite()) x.setZero();
        const Eigen::VectorXd x0 = x;
        int steps = 0;
        bool ok = iterate_bicgstab(c, x, &steps);
        stats_.iterations += steps;
        if (!ok) {
          // The factor was too stale: refresh it (now an exact inverse) and retry from scratch.
          stats_.solve_seconds += sw.seconds();
          factorize();
          x = x0;
          int more = 0;
          ok = iterate_bicgstab(c, x, &more);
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

double DiskSolver::refresh_cost() const {
  if (options_.refresh_cost > 0) return options_.refresh_cost;
  if (uses_ldu() && stats_.solve_operations > 0) {
    return options_.ldu_refresh_scale * stats_.factor_operations / stats_.solve_operations;
  }
  return 32;
}

Eigen::MatrixXd DiskSolver::direct_solve() {
  factorize();
  Stopwatch sw;
  Eigen::MatrixXd X;
  if (uses_ldu() && !ldu_->failed) {
    X.resize(b_.rows(), 2);
    for (int c = 0; c < 2; ++c) {
      Eigen::VectorXd x = b_.col(c);
      ldu_->d.solve(x);
      X.col(c) = x;
    }
  } else {
    X = lu_->solve(b_);
  }
  stats_.solve_seconds += sw.seconds();
  return X;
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
