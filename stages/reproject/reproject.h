// Re-projection (thesis §3.5.3, last step): every deformed source vertex to the closest point
// of the target surface.
#pragma once

#include <Eigen/Dense>

#include "common/json_io.h"
#include "common/map_io.h"
#include "common/mesh.h"
#include "common/untangle_map.h"
#include "refine_map.h"

namespace xparam {

struct ReprojectOptions {
  int threads = 0;  ///< 0: all cores (the result does not depend on it)
  /// After the projection, flipped image triangles are removed by local smoothing on the
  /// target (common/untangle_map.h); max_rounds = 0 disables it.
  UntangleOptions untangle;
  /// Before the untangling, the projected map is relaxed toward a locally rigid one on the
  /// target (refine_map.h).
  RefineOptions refine;
};

struct ReprojectResult {
  SurfaceMap map;
  double max_distance = 0;  ///< largest distance moved onto the surface
  double mean_distance = 0;
  RefineStats refine;
  int refine_flipped_exact = -1;  ///< flipped image triangles after the refinement (-1: not run)
  UntangleStats untangle;
  JointRelocationStats joint;  ///< the last step, on what untangling and refinement leave
  /// Wall-clock seconds of each step, for the log (not written to the map: outputs stay
  /// deterministic).
  struct Seconds {
    double tree = 0, projection = 0, untangle = 0, refine = 0, joint = 0;
  } seconds;
};

/// positions: #Vs by 3 deformed source vertices; source: the source mesh (#Vs vertices; its
/// faces and geometry drive the untangling); target: the target mesh.
ReprojectResult run_reproject(const ReprojectOptions& options, const Mesh& source,
                              const Mesh& target, const Eigen::MatrixXd& positions);

// Every option, for --params and the provenance (the project's convention: one list per
// options struct, next to its stage).
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ChartUntangleOptions, attempts, rings, ring_step, target_rings,
                                   kernel_passes, margin, tutte_sweeps, growth_steps, optimise,
                                   optimise_max_inverted, optimise_budget, relocation_passes,
                                   max_move, work_budget, max_cluster_vertices)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(UntangleOptions, chart, max_rounds, rings, grow_every, max_rings,
                                   passes, search_rings, max_search_rings, fine_candidates,
                                   max_candidates, query_budget, min_query_budget, patience,
                                   repeats, repeat_max_fraction, joint_candidates,
                                   joint_triple_candidates, joint_plateau_rounds, joint_sweeps,
                                   joint_max_faces)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(RefineOptions, iterations, surface_weight, normal_weight,
                                   cg_iterations, max_bad_fraction, anderson, half_steps, max_step)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ReprojectOptions, threads, untangle, refine)

}  // namespace xparam
