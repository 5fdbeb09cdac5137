// Shared post-processing of a raw skeleton (from any method) into the final Skeleton: graph
// clean-up (duplicate edges, components, cycles beyond the genus), removal of nodes that own no
// surface vertex, pruning of spurious terminal branches, centring of the nodes inside the
// surface, clean per-branch surface regions, continuous skeleton coordinates and radii.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/mesh.h"
#include "common/skeleton.h"
#include "stages/skeletonize/raw_skeleton.h"

namespace xparam {

struct FinalizeOptions {
  /// A terminal branch is pruned when its length is below this multiple of the inscribed radius
  /// (distance to the surface) at the junction it hangs from, or when its terminal lies closer
  /// than this multiple of the inscribed radius to a node off the branch (it does not stick out
  /// of the rest of the shape) ...
  double prune_length_ratio = 1.0;
  /// ... or when its length is below this multiple of its thickness (median over its nodes of
  /// the mean distance to their vertices): a bump about as long as it is wide, not a limb
  /// (0 disables) ...
  double prune_min_slenderness = 2.0;
  /// ... or when it owns fewer surface vertices than this fraction of the mesh's vertices ...
  double prune_vertex_fraction = 0.001;
  /// ... or fewer than this many vertices.
  int prune_min_vertices = 4;
  /// Node placement. "inside": keep the method's position (medially attracted for MCF, region
  /// centroid for level sets) when it is inside the surface, else the area-weighted centroid of
  /// the node's vertices if that is inside, else a point just inside the closest surface point.
  /// "centroid": prefer the centroid whenever it is inside and not much closer to the surface.
  std::string centring = "inside";
  /// Excursions: along a branch, a run of nodes entered and left by steps longer than this many
  /// times the branch's median step, whose bracketing nodes are close to each other (the curve
  /// ran out along a collapsed sheet and back), is straightened between its brackets. 0: off.
  double excursion_jump_ratio = 8.0;
  /// Continuous coordinate of a vertex on its branch. "visible": the nearest point of the whole
  /// branch polyline that the vertex sees (the straight segment between them stays inside the
  /// surface), so the coordinate follows the geometry even where the method's vertex-to-node
  /// record has drifted along a limb (MCF collapses can hand a limb's surface to nodes far
  /// toward its tip, e.g. a TOSCA cat's tail: vertices at its root owned by nodes near its
  /// middle); falls back to "window" when no candidate is visible. "window": the nearest point
  /// within projection_window segments of the vertex's node (the method's record).
  std::string projection = "visible";
  /// Half-width, in branch segments, of the window around a vertex's node on which its position
  /// is projected for the continuous coordinate (projection "window", and the fallback).
  int projection_window = 3;
  /// Jacobi iterations smoothing the arc-length coordinate over each branch region.
  int coordinate_smoothing = 4;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(FinalizeOptions, prune_length_ratio, prune_min_slenderness,
                                   prune_vertex_fraction, prune_min_vertices, centring, excursion_jump_ratio,
                                   projection, projection_window, coordinate_smoothing)

/// What finalize did (for logs and tests).
struct FinalizeStats {
  int raw_nodes = 0;
  int removed_empty_nodes = 0;
  int pruned_branches = 0;
  int relabelled_vertices = 0;  ///< vertices moved to another branch to keep regions connected
  int removed_cycle_edges = 0;
  int nodes_moved_inside = 0;  ///< node placements that were outside the surface, moved in
  int excursion_nodes = 0;     ///< nodes of branch excursions straightened
  /// Vertices whose "visible" coordinate lies outside the window around their node (the
  /// method's vertex-to-node record was off along the branch there).
  int reprojected_vertices = 0;
  int nodes_outside = 0;       ///< nodes every inside candidate failed for (should be 0)
};

/// Turns `raw` (computed on `mesh`) into the final skeleton. Deterministic. Throws
/// AlgorithmError if `raw` is inconsistent (sizes, indices, non-finite positions).
Skeleton finalize_skeleton(const Mesh& mesh, const RawSkeleton& raw,
                           const FinalizeOptions& options = FinalizeOptions(),
                           FinalizeStats* stats = nullptr);

}  // namespace xparam
