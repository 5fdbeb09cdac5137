// Stage 1 (thesis §3.2): curve skeleton with a dense skeleton-to-surface map.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/mesh.h"
#include "common/skeleton.h"
#include "stages/skeletonize/finalize_skeleton.h"
#include "stages/skeletonize/mcf_skeleton.h"

#if __has_include("stages/skeletonize/levelset_skeleton.h")
#include "stages/skeletonize/levelset_skeleton.h"
#define XPARAM_SKELETONIZE_HAVE_LEVELSET 1
#else
#define XPARAM_SKELETONIZE_HAVE_LEVELSET 0
#endif

namespace xparam {

struct SkeletonizeOptions {
  /// "mcf" (mean-curvature-flow contraction) or "levelset" (geodesic level-set Reeb graph).
  std::string method = "mcf";
  McfOptions mcf;
#if XPARAM_SKELETONIZE_HAVE_LEVELSET
  LevelSetSkeletonOptions levelset;
#endif
  FinalizeOptions finalize;
};
#if XPARAM_SKELETONIZE_HAVE_LEVELSET
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SkeletonizeOptions, method, mcf, levelset, finalize)
#else
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SkeletonizeOptions, method, mcf, finalize)
#endif

/// True if `method` is compiled into this build.
bool skeletonize_method_available(const std::string& method);

/// Computes the skeleton of a closed, manifold, single-component mesh (load it with load_mesh).
/// Throws UsageError for an unknown or unavailable method, AlgorithmError on failure.
Skeleton run_skeletonize(const SkeletonizeOptions& options, const Mesh& mesh);

}  // namespace xparam

namespace xparam {

/// #V by 3 colours in [0, 1] visualising the skeleton map: hue by branch, brightness by the
/// arc-length parameter along the branch (dark at its first node, bright at its last).
Eigen::MatrixXd skeleton_map_colors(const Skeleton& skeleton);
/// #N by 3 node colours: terminals red, junctions blue, chain nodes grey.
Eigen::MatrixXd skeleton_node_colors(const Skeleton& skeleton);

}  // namespace xparam
