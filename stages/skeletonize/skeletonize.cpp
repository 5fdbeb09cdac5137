#include "stages/skeletonize/skeletonize.h"

#include <cmath>
#include <sstream>

#include "common/errors.h"
#include "common/log.h"

namespace xparam {

bool skeletonize_method_available(const std::string& method) {
  if (method == "mcf") return true;
  if (method == "levelset") return XPARAM_SKELETONIZE_HAVE_LEVELSET != 0;
  return false;
}

Skeleton run_skeletonize(const SkeletonizeOptions& options, const Mesh& mesh) {
  RawSkeleton raw;
  Stopwatch sw;
  if (options.method == "mcf") {
    McfStats st;
    raw = compute_mcf_skeleton(mesh, options.mcf, &st);
    std::ostringstream os;
    os << "mcf: " << st.iterations << " iterations, meso-skeleton " << st.meso_vertices
       << " vertices (" << st.fixed_vertices << " frozen), " << st.poles_used << " medial points, "
       << raw.node_positions.size() << " raw nodes, " << sw.seconds() << " s";
    log_verbose(os.str());
  } else if (options.method == "levelset") {
#if XPARAM_SKELETONIZE_HAVE_LEVELSET
    LevelSetSkeletonStats st;
    raw = compute_levelset_skeleton(mesh, options.levelset, &st);
    std::ostringstream os;
    os << "levelset: " << st.levels << " levels, " << raw.node_positions.size() << " raw nodes, "
       << sw.seconds() << " s";
    log_verbose(os.str());
#else
    throw UsageError("method 'levelset' not available in this build");
#endif
  } else {
    throw UsageError("unknown method '" + options.method + "' (expected mcf or levelset)");
  }
  Skeleton s = finalize_skeleton(mesh, raw, options.finalize);
  std::ostringstream os;
  os << "skeleton: " << s.nodes.size() << " nodes, " << s.edges.size() << " edges, "
     << s.terminals.size() << " terminals, " << s.junctions.size() << " junctions, D = " << s.D
     << " (" << sw.seconds() << " s)";
  log_info(os.str());
  return s;
}

}  // namespace xparam

namespace xparam {
namespace {

Eigen::Vector3d hsv_to_rgb(double h, double s, double v) {
  h = h - std::floor(h);
  const double hh = h * 6.0;
  const int i = static_cast<int>(hh) % 6;
  const double f = hh - std::floor(hh);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0:
      return {v, t, p};
    case 1:
      return {q, v, p};
    case 2:
      return {p, v, t};
    case 3:
      return {p, q, v};
    case 4:
      return {t, p, v};
    default:
      return {v, p, q};
  }
}

}  // namespace

Eigen::MatrixXd skeleton_map_colors(const Skeleton& s) {
  const Eigen::Index nv = static_cast<Eigen::Index>(s.vertex_coord.size());
  Eigen::MatrixXd C(nv, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    const SkeletonCoordinate& c = s.vertex_coord[static_cast<size_t>(i)];
    const double len = s.branches[static_cast<size_t>(c.branch)].length;
    const double u = len > 0 ? c.t / len : 0.5;
    const double hue = std::fmod(0.61803398875 * c.branch, 1.0);
    C.row(i) = hsv_to_rgb(hue, 0.85, 0.3 + 0.7 * u).transpose();
  }
  return C;
}

Eigen::MatrixXd skeleton_node_colors(const Skeleton& s) {
  Eigen::MatrixXd C(static_cast<Eigen::Index>(s.nodes.size()), 3);
  const std::vector<int> deg = s.degrees();
  for (size_t n = 0; n < s.nodes.size(); ++n) {
    Eigen::Vector3d c(0.6, 0.6, 0.6);
    if (deg[n] == 1) c = {0.9, 0.1, 0.1};
    if (deg[n] >= 3) c = {0.1, 0.2, 0.9};
    C.row(static_cast<Eigen::Index>(n)) = c.transpose();
  }
  return C;
}

}  // namespace xparam
