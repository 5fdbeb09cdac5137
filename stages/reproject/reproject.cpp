#include "reproject.h"

#include <cmath>

#include "common/aabb_tree.h"
#include "common/errors.h"

namespace xparam {

ReprojectResult run_reproject(const ReprojectOptions& options, const Mesh& target,
                              const Eigen::MatrixXd& positions) {
  if (positions.cols() != 3) throw AlgorithmError("run_reproject: positions must be #V by 3");
  if (!positions.allFinite()) throw AlgorithmError("run_reproject: non-finite positions");
  AabbTree tree(target);
  std::vector<ClosestPoint> cps = tree.closest_points(positions, options.threads);
  ReprojectResult r;
  const int n = static_cast<int>(positions.rows());
  r.map.target_face.resize(static_cast<size_t>(n));
  r.map.bary.resize(static_cast<size_t>(n));
  r.map.position.resize(static_cast<size_t>(n));
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const ClosestPoint& c = cps[static_cast<size_t>(i)];
    r.map.target_face[static_cast<size_t>(i)] = c.face;
    r.map.bary[static_cast<size_t>(i)] = c.bary;
    r.map.position[static_cast<size_t>(i)] = c.point;
    double d = std::sqrt(c.sq_distance);
    sum += d;
    r.max_distance = std::max(r.max_distance, d);
  }
  r.mean_distance = n > 0 ? sum / n : 0.0;
  return r;
}

}  // namespace xparam
