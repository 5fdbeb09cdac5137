#include "reproject.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/aabb_tree.h"
#include "common/errors.h"
#include "common/map_orientation.h"

namespace xparam {

ReprojectResult run_reproject(const ReprojectOptions& options, const Mesh& source,
                              const Mesh& target, const Eigen::MatrixXd& positions) {
  if (positions.cols() != 3) throw AlgorithmError("run_reproject: positions must be #V by 3");
  if (positions.rows() != source.num_vertices())
    throw AlgorithmError("run_reproject: " + std::to_string(positions.rows()) +
                         " positions for a source of " + std::to_string(source.num_vertices()) +
                         " vertices");
  if (!positions.allFinite()) throw AlgorithmError("run_reproject: non-finite positions");
  AabbTree tree(target);
  std::vector<ClosestPoint> cps = tree.closest_points(positions, options.threads);
  ReprojectResult r;
  for (size_t i = 0; i < cps.size(); ++i)
    r.max_distance = std::max(r.max_distance, std::sqrt(cps[i].sq_distance));
  double sum = 0;
  for (const ClosestPoint& c : cps) sum += std::sqrt(c.sq_distance);
  r.mean_distance = cps.empty() ? 0.0 : sum / static_cast<double>(cps.size());
  const Eigen::MatrixXd normals = face_unit_normals(target);
  const std::vector<ClosestPoint> projected = cps;
  r.untangle = untangle_map(options.untangle, source, target, tree, normals, cps);
  // The untangling's outcome is sensitive to its starting state: passes from the result of the
  // previous one often remove more flips (CGAL cow->bull 39 -> 26, camel->cow 105 -> 50).
  // Repeats run the smoothing/relocation rounds only: on the development pairs the charts'
  // second try gained little for much of the time (cow->bull 26 -> 17 flips, 1.2 -> 1.6 s).
  UntangleOptions repeat_options = options.untangle;
  repeat_options.chart.attempts = 0;
  // Many folds left (a poor map): repeating would cost much and rarely help.
  const bool repeat = r.untangle.flipped_after <= options.untangle_repeat_max_fraction *
                                                      static_cast<double>(source.num_faces());
  for (int pass = 1; repeat && pass < options.untangle_repeats && r.untangle.flipped_after > 0;
       ++pass) {
    const std::vector<ClosestPoint> previous = cps;
    const UntangleStats again = untangle_map(repeat_options, source, target, tree, normals, cps);
    const int before = r.untangle.flipped_after;
    if (again.flipped_after > before) {
      cps = previous;
      break;
    }
    r.untangle.flipped_after = again.flipped_after;
    r.untangle.rounds += again.rounds;
    r.untangle.relocated += again.relocated;
    r.untangle.budget_exhausted = r.untangle.budget_exhausted || again.budget_exhausted;
    ++r.untangle_passes;
    if (again.flipped_after >= before) break;
  }
  if (r.untangle_passes > 1) {
    r.untangle.moved_vertices = 0;
    for (size_t i = 0; i < cps.size(); ++i)
      if (cps[i].face != projected[i].face || cps[i].point != projected[i].point)
        ++r.untangle.moved_vertices;
  }
  const int n = static_cast<int>(positions.rows());
  r.map.target_face.resize(static_cast<size_t>(n));
  r.map.bary.resize(static_cast<size_t>(n));
  r.map.position.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const ClosestPoint& c = cps[static_cast<size_t>(i)];
    r.map.target_face[static_cast<size_t>(i)] = c.face;
    r.map.bary[static_cast<size_t>(i)] = c.bary;
    r.map.position[static_cast<size_t>(i)] = c.point;
  }
  return r;
}

}  // namespace xparam
