// Developer check of every DiskSolver kind (common/disk_embedding.h) against an exact SparseLU
// solve: a planar n x n grid with its border fixed, mean-value weights, then a few solves with
// randomly reweighted (asymmetric) weights, as in relax; prints the largest deviation from the
// SparseLU solution and the time of each kind. Exits 1 if a kind deviates by more than 1e-8.
// Build against a build tree (BUILD=/work/main/build-helper-rx):
//   g++ -O2 -std=c++17 -I/work/main -I/usr/include/eigen3 scripts/dev/check_disk_solvers.cpp \
//       $BUILD/libxparam_common.a -lpthread -o /tmp/check_disk_solvers
//   /tmp/check_disk_solvers [n=40] [solves=6]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "common/disk_embedding.h"
#include "common/mean_value_weights.h"

using namespace xparam;

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 40;
  const int solves = argc > 2 ? std::atoi(argv[2]) : 6;
  const int nv = (n + 1) * (n + 1);
  Eigen::MatrixXd V(nv, 3);
  unsigned seed = 12345;
  auto rnd = [&] {  // deterministic, in [0, 1)
    seed = seed * 1103515245u + 12345u;
    return static_cast<double>((seed >> 8) & 0xffffff) / 16777216.0;
  };
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      const bool border = x == 0 || y == 0 || x == n || y == n;
      const double jx = border ? 0 : 0.3 * (rnd() - 0.5), jy = border ? 0 : 0.3 * (rnd() - 0.5);
      V.row(y * (n + 1) + x) << (x + jx) / n, (y + jy) / n, 0.0;
    }
  Eigen::MatrixXi F(2 * n * n, 3);
  int f = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int a = y * (n + 1) + x, b = a + 1, c = a + n + 1, d = c + 1;
      F.row(f++) << a, b, d;
      F.row(f++) << a, d, c;
    }
  std::vector<int> boundary;
  for (int i = 0; i < nv; ++i) {
    const int x = i % (n + 1), y = i / (n + 1);
    if (x == 0 || y == 0 || x == n || y == n) boundary.push_back(i);
  }
  EdgeWeights w0 = mean_value_weights(V, F);
  normalize_rows(w0);
  // The weight sets of the successive solves (each a random reweighting of the previous one).
  std::vector<EdgeWeights> ws{w0};
  for (int s = 1; s < solves; ++s) {
    EdgeWeights w = ws.back();
    for (double& x : w.weight) x *= std::pow(0.5 + rnd(), 0.5);
    normalize_rows(w);
    ws.push_back(w);
  }
  Eigen::MatrixXd start = Eigen::MatrixXd::Zero(nv, 2);
  for (int b : boundary) start.row(b) = V.row(b).head<2>();
  // Reference: exact SparseLU, every solve.
  std::vector<Eigen::MatrixXd> ref;
  {
    DiskSolverOptions o;
    o.kind = DiskSolverKind::kSparseLU;
    DiskSolver solver(w0, boundary, o);
    Eigen::MatrixXd uv = start;
    for (const auto& w : ws) {
      solver.solve(w, uv);
      ref.push_back(uv);
    }
  }
  int bad = 0;
  std::printf("%d x %d grid, %d vertices, %d solves\n", n, n, nv, solves);
  for (auto kind : {DiskSolverKind::kSparseLU, DiskSolverKind::kGmresStaleLU,
                    DiskSolverKind::kBiCGSTABStaleLU, DiskSolverKind::kGmresStaleLDLT,
                    DiskSolverKind::kLdu, DiskSolverKind::kGmresStaleLdu}) {
    DiskSolverOptions o;
    o.kind = kind;
    const auto t0 = std::chrono::steady_clock::now();
    DiskSolver solver(w0, boundary, o);
    Eigen::MatrixXd uv = start;
    double dev = 0;
    for (size_t s = 0; s < ws.size(); ++s) {
      solver.solve(ws[s], uv);
      dev = std::max(dev, (uv - ref[s]).cwiseAbs().maxCoeff());
    }
    const double sec =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const FlipCount fc = count_flips(uv, F);
    const DiskSolverStats& st = solver.stats();
    std::printf("%-12s max deviation %.2e, flips %d, %7.3f s, %d factorizations, %d steps",
                to_string(kind).c_str(), dev, fc.total(), sec, st.factorizations, st.iterations);
    if (st.factor_nonzeros > 0) std::printf(", L nonzeros %lld", st.factor_nonzeros);
    std::printf("\n");
    if (!(dev <= 1e-8) || fc.total() > 0) ++bad;
  }
  return bad > 0 ? 1 : 0;
}
