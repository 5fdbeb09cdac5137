// Re-projection (thesis §3.5.3, last step): every deformed source vertex to the closest point
// of the target surface.
#pragma once

#include <Eigen/Dense>

#include "common/json_io.h"
#include "common/map_io.h"
#include "common/mesh.h"

namespace xparam {

struct ReprojectOptions {
  int threads = 0;  ///< 0: all cores (the result does not depend on it)
};

struct ReprojectResult {
  SurfaceMap map;
  double max_distance = 0;   ///< largest distance moved onto the surface
  double mean_distance = 0;
};

/// positions: #Vs by 3 deformed source vertices; target: the target mesh.
ReprojectResult run_reproject(const ReprojectOptions& options, const Mesh& target,
                              const Eigen::MatrixXd& positions);

inline json reproject_options_to_json(const ReprojectOptions& o) { return {{"threads", o.threads}}; }

}  // namespace xparam
