#pragma once
// RawSkeleton: the common output of the skeleton extraction methods (mean-curvature-flow
// contraction in mcf_skeleton.h, geodesic level sets in levelset_skeleton.h) before the shared
// post-processing in finalize_skeleton.h (pruning, clean regions, centring, radii, continuous
// coordinates) turns it into a common/skeleton.h Skeleton.

#include <Eigen/Core>
#include <array>
#include <vector>

namespace xparam {

struct RawSkeleton {
  /// #N node positions (may lie anywhere; finalize re-centres them).
  std::vector<Eigen::Vector3d> node_positions;
  /// #E undirected edges (node index pairs, a != b, no duplicates required but tolerated).
  std::vector<std::array<int, 2>> edges;
  /// #V node index per surface vertex of the (repaired) mesh, every entry in [0, #N).
  std::vector<int> vertex_node;
  /// Optional: #V contracted vertex positions (MCF: the meso-skeleton position of each vertex);
  /// empty when the method has none. Informational: finalize_skeleton projects the surface
  /// positions (which vary continuously) for the continuous coordinate.
  std::vector<Eigen::Vector3d> vertex_contracted;
};

}  // namespace xparam
