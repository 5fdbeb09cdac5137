// Re-projection (thesis §3.5.3, last step): every deformed source vertex to the closest point
// of the target surface.
#pragma once

#include <Eigen/Dense>

#include "common/json_io.h"
#include "common/map_io.h"
#include "common/mesh.h"
#include "common/untangle_map.h"

namespace xparam {

struct ReprojectOptions {
  int threads = 0;  ///< 0: all cores (the result does not depend on it)
  /// After the projection, flipped image triangles are removed by local smoothing on the
  /// target (common/untangle_map.h); max_rounds = 0 disables it.
  UntangleOptions untangle;
  /// Untangling passes at most, each from the previous one's result, while flips decrease
  /// (the repeated passes run untangle_map's rounds without its chart step).
  int untangle_repeats = 3;
  /// ... only when at most this fraction of the source triangles is still flipped after the
  /// first pass.
  double untangle_repeat_max_fraction = 0.01;
};

struct ReprojectResult {
  SurfaceMap map;
  double max_distance = 0;  ///< largest distance moved onto the surface
  double mean_distance = 0;
  UntangleStats untangle;
  int untangle_passes = 1;  ///< passes run
};

/// positions: #Vs by 3 deformed source vertices; source: the source mesh (#Vs vertices; its
/// faces and geometry drive the untangling); target: the target mesh.
ReprojectResult run_reproject(const ReprojectOptions& options, const Mesh& source,
                              const Mesh& target, const Eigen::MatrixXd& positions);

inline json reproject_options_to_json(const ReprojectOptions& o) {
  return {{"threads", o.threads},
          {"untangle",
           {{"max_rounds", o.untangle.max_rounds},
            {"rings", o.untangle.rings},
            {"grow_every", o.untangle.grow_every},
            {"max_rings", o.untangle.max_rings},
            {"passes", o.untangle.passes},
            {"search_rings", o.untangle.search_rings},
            {"max_search_rings", o.untangle.max_search_rings},
            {"patience", o.untangle.patience},
            {"max_candidates", o.untangle.max_candidates},
            {"query_budget", o.untangle.query_budget},
            {"fine_candidates", o.untangle.fine_candidates},
            {"repeats", o.untangle_repeats},
            {"repeat_max_fraction", o.untangle_repeat_max_fraction},
            {"chart",
             {{"attempts", o.untangle.chart.attempts},
              {"rings", o.untangle.chart.rings},
              {"ring_step", o.untangle.chart.ring_step},
              {"target_rings", o.untangle.chart.target_rings},
              {"kernel_passes", o.untangle.chart.kernel_passes},
              {"margin", o.untangle.chart.margin},
              {"max_move", o.untangle.chart.max_move},
              {"growth_steps", o.untangle.chart.growth_steps},
              {"optimise", o.untangle.chart.optimise},
              {"optimise_max_inverted", o.untangle.chart.optimise_max_inverted},
              {"optimise_budget", o.untangle.chart.optimise_budget},
              {"tutte_sweeps", o.untangle.chart.tutte_sweeps},
              {"work_budget", o.untangle.chart.work_budget},
              {"relocation_passes", o.untangle.chart.relocation_passes},
              {"max_cluster_vertices", o.untangle.chart.max_cluster_vertices}}}}}};
}

}  // namespace xparam
