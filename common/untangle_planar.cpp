#include "common/untangle_planar.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <string>

#include "common/errors.h"

namespace xparam {
namespace {

// chi(D, eps) = (D + sqrt(eps^2 + D^2)) / 2 and its derivative in D, both without cancellation
// for D < 0.
double chi(double d, double eps) {
  const double r = std::sqrt(eps * eps + d * d);
  return d >= 0 ? 0.5 * (d + r) : 0.5 * eps * eps / (r - d);
}
double chi_derivative(double d, double eps) {
  const double r = std::sqrt(eps * eps + d * d);
  return d >= 0 ? 0.5 * (1.0 + d / r) : 0.5 * eps * eps / (r * (r - d));
}

class Energy {
 public:
  Energy(const PlanarUntangleOptions& options, const std::vector<std::array<int, 3>>& tris,
         const std::vector<Eigen::Matrix2d>& reference, int num_free,
         const std::vector<Eigen::Vector2d>& P)
      : opt_(options), tris_(tris), num_free_(num_free), P_(P) {
    // Scale of the references: their total area equals the current total signed area.
    double ref_area = 0, cur_area = 0, cur_abs = 0;
    for (size_t t = 0; t < tris.size(); ++t) {
      ref_area += 0.5 * std::abs(reference[t].determinant());
      const double a = 0.5 * cross(t, P);
      cur_area += a;
      cur_abs += std::abs(a);
    }
    const double target = cur_area > 0 ? cur_area : cur_abs;
    const double s = std::sqrt(target / ref_area);
    inv_.resize(tris.size());
    area_.resize(tris.size());
    for (size_t t = 0; t < tris.size(); ++t) {
      const Eigen::Matrix2d R = s * reference[t];
      inv_[t] = R.inverse();
      area_[t] = 0.5 * std::abs(R.determinant());
    }
  }

  // Signed doubled area of triangle t at positions P.
  double cross(size_t t, const std::vector<Eigen::Vector2d>& P) const {
    const Eigen::Vector2d u =
        P[static_cast<size_t>(tris_[t][1])] - P[static_cast<size_t>(tris_[t][0])];
    const Eigen::Vector2d v =
        P[static_cast<size_t>(tris_[t][2])] - P[static_cast<size_t>(tris_[t][0])];
    return u.x() * v.y() - u.y() * v.x();
  }

  void set(const Eigen::VectorXd& x) {
    for (int i = 0; i < num_free_; ++i) P_[static_cast<size_t>(i)] = x.segment<2>(2 * i);
  }
  Eigen::VectorXd get() const {
    Eigen::VectorXd x(2 * num_free_);
    for (int i = 0; i < num_free_; ++i) x.segment<2>(2 * i) = P_[static_cast<size_t>(i)];
    return x;
  }
  const std::vector<Eigen::Vector2d>& positions() const { return P_; }

  // Smallest det J and the number of triangles with det J <= min_det, at x.
  double min_det(const Eigen::VectorXd& x, int* inverted) {
    set(x);
    double m = std::numeric_limits<double>::infinity();
    *inverted = 0;
    for (size_t t = 0; t < tris_.size(); ++t) {
      const double d = jacobian(t).determinant();
      m = std::min(m, d);
      if (!(d > opt_.min_det)) ++*inverted;
    }
    return m;
  }

  // E_eps(x) and its gradient.
  double evaluate(const Eigen::VectorXd& x, double eps, Eigen::VectorXd* grad) {
    set(x);
    grad->setZero(x.size());
    double e = 0;
    const double th = opt_.theta;
    for (size_t t = 0; t < tris_.size(); ++t) {
      const Eigen::Matrix2d J = jacobian(t);
      const double det = J.determinant();
      const double c = chi(det, eps);
      const double dc = chi_derivative(det, eps);
      const double fro = J.squaredNorm();
      const double g = (1 - th) * fro + th * (det * det + 1);
      e += area_[t] * g / c;
      Eigen::Matrix2d cof;  // d det / d J
      cof << J(1, 1), -J(1, 0), -J(0, 1), J(0, 0);
      const Eigen::Matrix2d dg = (1 - th) * 2.0 * J + th * 2.0 * det * cof;
      const Eigen::Matrix2d dJ = area_[t] * (dg / c - (g * dc / (c * c)) * cof);
      // J = D inv, D = [p1 - p0, p2 - p0]: dE/dD = dE/dJ inv^T.
      const Eigen::Matrix2d dD = dJ * inv_[t].transpose();
      const int a = tris_[t][0], b = tris_[t][1], d = tris_[t][2];
      if (a < num_free_) grad->segment<2>(2 * a) -= dD.col(0) + dD.col(1);
      if (b < num_free_) grad->segment<2>(2 * b) += dD.col(0);
      if (d < num_free_) grad->segment<2>(2 * d) += dD.col(1);
    }
    evaluations_ += static_cast<long long>(tris_.size());
    return e;
  }

  long long evaluations() const { return evaluations_; }

 private:
  Eigen::Matrix2d jacobian(size_t t) const {
    Eigen::Matrix2d D;
    D.col(0) = P_[static_cast<size_t>(tris_[t][1])] - P_[static_cast<size_t>(tris_[t][0])];
    D.col(1) = P_[static_cast<size_t>(tris_[t][2])] - P_[static_cast<size_t>(tris_[t][0])];
    return D * inv_[t];
  }

  const PlanarUntangleOptions& opt_;
  const std::vector<std::array<int, 3>>& tris_;
  int num_free_;
  std::vector<Eigen::Vector2d> P_;
  std::vector<Eigen::Matrix2d> inv_;
  std::vector<double> area_;
  long long evaluations_ = 0;
};

// L-BFGS with a backtracking (Armijo) line search on E_eps from x; returns the iterations and
// the energies at the start and at the end.
int minimise(Energy& energy, double eps, const PlanarUntangleOptions& opt, Eigen::VectorXd& x,
             long long max_evaluations, double* e_start, double* e_end) {
  Eigen::VectorXd g, g_new, x_new;
  double e = energy.evaluate(x, eps, &g);
  *e_start = e;
  std::deque<Eigen::VectorXd> S, Y;
  std::deque<double> rho;
  int it = 0;
  for (; it < opt.max_inner; ++it) {
    if (max_evaluations > 0 && energy.evaluations() > max_evaluations) break;
    // Two-loop recursion: d = -H g.
    Eigen::VectorXd q = g;
    std::vector<double> alpha(S.size());
    for (size_t k = S.size(); k-- > 0;) {
      alpha[k] = rho[k] * S[k].dot(q);
      q -= alpha[k] * Y[k];
    }
    double gamma = 1.0;
    if (!S.empty()) gamma = S.back().dot(Y.back()) / Y.back().squaredNorm();
    Eigen::VectorXd d = gamma * q;
    for (size_t k = 0; k < S.size(); ++k) {
      const double beta = rho[k] * Y[k].dot(d);
      d += (alpha[k] - beta) * S[k];
    }
    d = -d;
    double slope = g.dot(d);
    if (!(slope < 0)) {
      S.clear();
      Y.clear();
      rho.clear();
      d = -g;
      slope = -g.squaredNorm();
      if (!(slope < 0)) break;  // stationary
    }
    // First step of a fresh history: move the fastest vertex by about the triangles' size.
    double step = 1.0;
    if (S.empty()) {
      const double dmax = d.cwiseAbs().maxCoeff();
      if (dmax > 0) step = std::min(1.0, 1e-2 / dmax);
    }
    bool ok = false;
    double e_new = e;
    for (int ls = 0; ls < 40; ++ls) {
      x_new = x + step * d;
      e_new = energy.evaluate(x_new, eps, &g_new);
      if (std::isfinite(e_new) && e_new <= e + 1e-4 * step * slope) {
        ok = true;
        break;
      }
      step *= 0.5;
    }
    if (!ok) break;
    const Eigen::VectorXd s = x_new - x, y = g_new - g;
    const double sy = s.dot(y);
    if (sy > 1e-16 * s.norm() * y.norm()) {
      S.push_back(s);
      Y.push_back(y);
      rho.push_back(1.0 / sy);
      if (static_cast<int>(S.size()) > opt.memory) {
        S.pop_front();
        Y.pop_front();
        rho.pop_front();
      }
    }
    const double decrease = e - e_new;
    x = x_new;
    g = g_new;
    e = e_new;
    if (decrease <= opt.inner_tolerance * std::abs(e)) {
      ++it;
      break;
    }
  }
  *e_end = e;
  return it;
}

// Whether the boundary of the triangles' union (edges without a twin; their endpoints are the
// fixed vertices when every free vertex is interior) is made of simple, non-crossing,
// positively oriented loops: without that no placement of the free vertices is fold-free.
// Unusual boundaries (a vertex with two outgoing boundary edges) are not judged: true.
bool boundary_admits_fold_free(const std::vector<std::array<int, 3>>& tris,
                               const std::vector<Eigen::Vector2d>& P) {
  std::vector<std::pair<long long, long long>> half;  // (a, b) directed
  half.reserve(3 * tris.size());
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k)
      half.emplace_back(t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]);
  std::vector<std::pair<long long, long long>> sorted = half;
  std::sort(sorted.begin(), sorted.end());
  std::vector<std::pair<int, int>> edges;
  for (const auto& h : half)
    if (!std::binary_search(sorted.begin(), sorted.end(), std::make_pair(h.second, h.first)))
      edges.emplace_back(static_cast<int>(h.first), static_cast<int>(h.second));
  if (edges.empty() || edges.size() > 4000) return true;
  // Total signed area enclosed by the boundary loops.
  double area = 0;
  for (const auto& e : edges) {
    const Eigen::Vector2d& a = P[static_cast<size_t>(e.first)];
    const Eigen::Vector2d& b = P[static_cast<size_t>(e.second)];
    area += a.x() * b.y() - a.y() * b.x();
  }
  if (!(area > 0)) return false;
  auto orient = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
    const double v = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    return (v > 0) - (v < 0);
  };
  for (size_t i = 0; i < edges.size(); ++i)
    for (size_t j = i + 1; j < edges.size(); ++j) {
      const int a = edges[i].first, b = edges[i].second, c = edges[j].first, d = edges[j].second;
      if (a == c || a == d || b == c || b == d) continue;  // adjacent edges share a vertex
      const Eigen::Vector2d &pa = P[static_cast<size_t>(a)], &pb = P[static_cast<size_t>(b)],
                            &pc = P[static_cast<size_t>(c)], &pd = P[static_cast<size_t>(d)];
      if (orient(pa, pb, pc) * orient(pa, pb, pd) < 0 &&
          orient(pc, pd, pa) * orient(pc, pd, pb) < 0)
        return false;  // proper crossing
    }
  return true;
}

}  // namespace

PlanarUntangleResult untangle_planar(const PlanarUntangleOptions& options,
                                     const std::vector<std::array<int, 3>>& tris,
                                     const std::vector<Eigen::Matrix2d>& reference, int num_free,
                                     std::vector<Eigen::Vector2d>& P) {
  const std::string fn = "untangle_planar: ";
  if (reference.size() != tris.size())
    throw AlgorithmError(fn + std::to_string(reference.size()) + " reference shapes for " +
                         std::to_string(tris.size()) + " triangles");
  if (num_free < 0 || num_free > static_cast<int>(P.size()))
    throw AlgorithmError(fn + "free count " + std::to_string(num_free) + " out of range");
  for (size_t t = 0; t < tris.size(); ++t) {
    for (int k = 0; k < 3; ++k)
      if (tris[t][static_cast<size_t>(k)] < 0 ||
          tris[t][static_cast<size_t>(k)] >= static_cast<int>(P.size()))
        throw AlgorithmError(fn + "triangle " + std::to_string(t) + " has a corner out of range");
    if (!(reference[t].determinant() > 0))
      throw AlgorithmError(fn + "reference shape " + std::to_string(t) +
                           " is degenerate or inverted");
  }
  PlanarUntangleResult r;
  if (tris.empty()) {
    r.untangled = true;
    return r;
  }
  Energy energy(options, tris, reference, num_free, P);
  Eigen::VectorXd x = energy.get();
  int inverted = 0;
  double detmin = energy.min_det(x, &inverted);
  r.inverted_before = inverted;
  if (inverted > 0 && num_free > 0 && !boundary_admits_fold_free(tris, P)) {
    r.boundary_tangled = true;
  } else if (inverted > 0 && num_free > 0) {
    int best_inverted = inverted, since_best = 0;
    // The paper's first eps.
    double eps = std::sqrt(1e-12 + 0.04 * std::pow(std::min(detmin, 0.0), 2));
    for (int outer = 0; outer < options.max_outer; ++outer) {
      if (options.max_evaluations > 0 && energy.evaluations() > options.max_evaluations) break;
      ++r.outer_iterations;
      double e_prev = 0, e = 0;
      r.inner_iterations += minimise(energy, eps, options, x, options.max_evaluations, &e_prev, &e);
      detmin = energy.min_det(x, &inverted);
      // The paper's rule: lower eps in proportion to the progress made.
      const double sigma = std::max(1.0 - e / e_prev, 0.1);
      const double mu = (1.0 - sigma) * chi(detmin, eps);
      eps = detmin < mu ? 2.0 * std::sqrt(mu * (mu - detmin)) : 1e-10;
      if (inverted == 0 && (options.stop_when_untangled ||
                            std::abs(e_prev - e) <= options.outer_tolerance * std::abs(e)))
        break;
      if (inverted < best_inverted) {
        best_inverted = inverted;
        since_best = 0;
      } else if (inverted > 0 && ++since_best >= options.patience) {
        break;
      }
    }
  }
  detmin = energy.min_det(x, &inverted);
  energy.set(x);
  P = energy.positions();
  r.inverted_after = inverted;
  r.untangled = inverted == 0;
  r.min_det_after = detmin;
  r.evaluations = energy.evaluations();
  return r;
}

}  // namespace xparam
