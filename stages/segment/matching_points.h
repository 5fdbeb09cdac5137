// Matching points on the open boundary loops of a part pair (thesis §3.4.1, Fig. 3.6), chosen
// from a reference direction defined on the skeletons.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "common/mesh.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "stages/segment/skeleton_cuts.h"

namespace xparam {

/// The loop vertex whose direction from `centre`, projected into the plane with normal
/// `normal`, makes the smallest angle with `direction` (also projected). Ties: earlier in the
/// loop. Returns -1 for an empty loop.
int loop_vertex_toward(const Mesh& mesh, const std::vector<int>& loop,
                       const Eigen::Vector3d& centre, const Eigen::Vector3d& normal,
                       const Eigen::Vector3d& direction);

/// The loop vertex nearest (Euclidean) to `point`.
int nearest_loop_vertex(const Mesh& mesh, const std::vector<int>& loop,
                        const Eigen::Vector3d& point);

/// Reference directions at a cut on both skeletons, each a unit vector orthogonal to its cut
/// tangent; `feature` is the source feature node they point to (-1 if none was found and the
/// caller must fall back to another rule).
struct ReferenceDirection {
  Eigen::Vector3d source = Eigen::Vector3d::Zero();
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  int feature = -1;
};

/// candidates: source feature nodes with their target partners (pairs); excluded: source nodes
/// not to use (the ends of the cut's own path). Picks the candidate nearest to the source cut
/// along the source skeleton among those at least `min_angle_sin` (sine of the angle to the cut
/// tangent) off the tangent on both skeletons; if none qualifies, the one with the largest
/// smaller sine, if above 0.15.
ReferenceDirection reference_direction(const Skeleton& ss, const Skeleton& ts,
                                       const CutPoint& source_cut, const CutPoint& target_cut,
                                       const std::vector<std::pair<int, int>>& candidates,
                                       const std::vector<int>& excluded, double min_angle_sin);

}  // namespace xparam
