// Initial embedding of every part pair on the unit disk (thesis §3.4.1, eqs. 3.1-3.7):
// mean-value (Floater) embedding with the open boundary on the circle by arc length, rotated so
// the matching points sit at the same angles on both sides, then a few Yoshizawa-Belyaev-Seidel
// stretch iterations; then each target disk is turned by the rotation that least distorts
// the composite map (twist_search.h).
#pragma once

#include <string>
#include <vector>

#include "common/embedding_io.h"
#include "common/json_io.h"
#include "common/mesh.h"
#include "common/part_mesh.h"
#include "common/parts.h"
#include "stages/embed/twist_search.h"

namespace xparam {

struct EmbedOptions {
  /// Cap on the YBS stretch iterations (eqs. 3.6-3.7). The thesis only wants extreme stretch
  /// kept from dominating the relaxation, not the stretch optimum.
  int stretch_iterations = 10;
  /// Stop rule: an iteration is kept only if it lowers the Sander L2 stretch of the disk; the
  /// iterations stop after the first one that lowers it by less than this fraction (or one that
  /// does not lower it at all, which is undone), or at the cap. So the stretch never increases.
  double stretch_min_decrease = 0.01;
  /// Linear solver for eq. 3.3: "lu", "gmres-lu", "bicgstab-lu", "gmres-ldlt", "ldu" or
  /// "gmres-ldu" (common/disk_embedding.h). ldu (exact: the supernodal AMD-ordered LDU
  /// factor, refactorised for every solve): the YBS iterations change the weights too much for
  /// a stale factor to pay off. CPU time of the whole stage, one thread: tosca horse0->horse5
  /// 0.54 s against 0.67 s for gmres-ldu and 1.11 s for gmres-lu (the old default); the
  /// 111k-vertex subdivided cat pair 4.1 s against 4.4 s and 8.2 s; the 210k-vertex subdivided
  /// david pair (two threads) 12.8 s against 13.3 s and 30.5 s.
  std::string solver = "ldu";
  /// Turn each target disk by the rotation that makes the part's composite map least
  /// distorted (twist_search.h), for parts with one automatic matching point; the skeleton-based
  /// matching point then only picks the basin. User matching points are never moved.
  bool twist_search = true;
  TwistSearchOptions twist;
  /// Worker threads over the part sides (results do not depend on it).
  int threads = 2;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(EmbedOptions, stretch_iterations, stretch_min_decrease, solver,
                                   twist_search, twist, threads)

/// Embeds one local disk: `circle_uv` #circle by 2 positions of pm.circle (on the unit circle,
/// counter-clockwise). Returns the side with uv and stats filled. Throws AlgorithmError naming
/// `label` if the result has flipped or degenerate triangles.
EmbeddedSide embed_part_side(const PartMesh& pm, const Eigen::MatrixXd& circle_uv,
                             const EmbedOptions& options, const std::string& label);

/// Circle positions of both open loops of a part pair: arc length, with the matching points at
/// the same angles on both sides (one point: angle 0; two: the first at 0, the second at
/// pi (f_s + f_t) where f is the arc-length fraction from the first to the second on each side,
/// and arc length piecewise between them). `angles` receives the matching points' angles.
/// Throws InvalidInputError(file, ...) if a matching point is not on its open loop or there
/// are not 1 or 2 of them.
void matched_circles(const PartMesh& source, const PartMesh& target,
                     const std::vector<MatchingPoint>& matching_points, const std::string& file,
                     const std::string& where, Eigen::MatrixXd* source_circle,
                     Eigen::MatrixXd* target_circle, std::vector<double>* angles);

/// All parts. `parts_file` names parts.json in messages. Throws InvalidInputError when a part
/// does not fit the meshes, AlgorithmError naming the part when an embedding folds (the
/// lowest part and side when several fail). The sides are embedded on `options.threads`
/// threads, largest first; the result does not depend on the thread count.
Embedding run_embed(const EmbedOptions& options, const Segmentation& seg, const Mesh& source,
                    const Mesh& target, const std::string& parts_file);

}  // namespace xparam
