#include "reproject.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "common/aabb_tree.h"
#include "common/errors.h"
#include "common/log.h"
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
  ReprojectResult r;
  Stopwatch clock;
  auto lap = [&clock](double& into) {
    into += clock.seconds();
    clock = Stopwatch();
  };
  AabbTree tree(target);
  lap(r.seconds.tree);
  std::vector<ClosestPoint> cps = tree.closest_points(positions, options.threads);
  for (size_t i = 0; i < cps.size(); ++i)
    r.max_distance = std::max(r.max_distance, std::sqrt(cps[i].sq_distance));
  double sum = 0;
  for (const ClosestPoint& c : cps) sum += std::sqrt(c.sq_distance);
  r.mean_distance = cps.empty() ? 0.0 : sum / static_cast<double>(cps.size());
  const Eigen::MatrixXd normals = face_unit_normals(target);
  lap(r.seconds.projection);
  RefineOptions refine = options.refine;
  refine.threads = options.threads;
  // Untangle, then refine (which adds no flipped triangle by the evaluation's test), then untangle
  // again where flipped triangles are left: the refinement has moved their surroundings, and
  // what was stuck before may come loose (CGAL pairs cow->bull 6 -> 2, triceratops->diplodocus
  // 8 -> 7, homer->man 22 -> 20, camel->cow 20 -> 16; tosca horse shuffle seed 1 2 -> 1).
  // The flipped_image_faces flags of the current images travel along, so that no step tests
  // the whole map again to find what the previous one knew.
  std::vector<char> flipped;
  const int flipped_at_start = count_flipped_images(source.F, cps, tree, normals, &flipped);
  // The meshes' untangling geometry, built once if any step needs it.
  std::optional<UntangleGeometry> geometry;
  auto shared = [&]() -> const UntangleGeometry* {
    if (!geometry) geometry.emplace(source, target);
    return &*geometry;
  };
  r.untangle = untangle_map(options.untangle, source, target, tree, normals, cps, &flipped,
                            flipped_at_start > 0 ? shared() : nullptr);
  lap(r.seconds.untangle);
  r.refine = refine_map(refine, source, target, tree, normals, cps, &flipped);
  if (r.refine.iterations > 0 && !r.refine.skipped && options.untangle.max_rounds > 0) {
    const int now = static_cast<int>(std::count(flipped.begin(), flipped.end(), 1));
    r.refine_flipped_exact = now;
    if (now > 0) {
      const UntangleStats again =
          untangle_map(options.untangle, source, target, tree, normals, cps, &flipped, shared());
      r.untangle.flipped_after = again.flipped_after;
      r.untangle.moved_vertices += again.moved_vertices;
      r.untangle.relocated += again.relocated;
      r.untangle.rounds += again.rounds;
      r.untangle.budget_exhausted = r.untangle.budget_exhausted || again.budget_exhausted;
    } else {
      r.untangle.flipped_after = now;
    }
  }
  lap(r.seconds.refine);
  if (options.untangle.max_rounds > 0 && r.untangle.flipped_after > 0) {
    r.joint = relocate_corners_jointly(options.untangle, source, target, tree, normals, cps,
                                       &flipped, shared());
    r.untangle.flipped_after = r.joint.flipped_after;
  }
  lap(r.seconds.joint);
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
