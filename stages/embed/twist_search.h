// Twist of a part pair's disks: the rotation of the target disk that makes the composite map
// source part -> disk -> target part least distorted. The matching point that fixes the disks'
// relative rotation comes from the skeletons (segment); against the identity ground truth of
// tosca wolf and horse it was 7-30 degrees off on terminal parts (46 on a horse ear) where the
// reference feature lies far along a bending chain, and a twisted boundary shears the part map.
// With one matching point the target disk's circle is placed by arc length from it, and the
// embedding (linear in the circle for fixed weights; YBS weights depend on the rotation-invariant
// stretch only) turns rigidly with it, so trying a rotation is rotating the target uv.
#pragma once

#include <Eigen/Dense>

#include "common/json_io.h"
#include "common/part_mesh.h"

namespace xparam {

struct TwistSearchOptions {
  /// Largest rotation tried either way, degrees.
  double max_angle = 45;
  /// Step of the coarse scan, degrees; the best coarse angle is then refined to step / 4.
  double step = 3;
  /// A rotation is applied only if it lowers the distortion energy by at least this fraction
  /// (flat energy: a round limb, where the skeleton's reference is as good as any).
  double min_gain = 0.03;
  /// Apply only a minimum strictly inside the range (more than step / 2 from +-max_angle): an
  /// energy still falling at the range's end means the shapes differ too much for the energy to
  /// point at the right rotation (CGAL cow->bull legs ran to the limit).
  bool interior_only = true;
  /// Per-triangle cap of the symmetric Dirichlet energy (folded or collapsed images near the
  /// disk centre would otherwise decide alone).
  double energy_cap = 50;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(TwistSearchOptions, max_angle, step, min_gain, interior_only,
                                   energy_cap)

struct TwistSearchResult {
  double angle = 0;           ///< radians, counter-clockwise in the target disk; 0 if not applied
  double best_angle = 0;      ///< the minimiser found, applied or not
  double energy_at_zero = 0;  ///< mean capped symmetric Dirichlet energy of the composite map
  double energy = 0;          ///< ... at best_angle
  int evaluations = 0;
  bool applied = false;
};

/// source/target: the part's local meshes; source_uv, target_uv: #local by 2 disk embeddings
/// (valid, boundary on the unit circle). The energy at angle a: every real source vertex is
/// mapped to the target surface through the point R(-a) uv_s in the target disk; each real
/// source triangle is compared with its image by the symmetric Dirichlet energy of the affine
/// map between them (the source scaled to the target part's area), capped, area-weighted mean.
/// Throws InvalidInputError("twist_search", ...) for mismatched sizes or invalid options.
TwistSearchResult twist_search(const PartMesh& source, const Eigen::MatrixXd& source_uv,
                               const PartMesh& target, const Eigen::MatrixXd& target_uv,
                               const TwistSearchOptions& options = {});

/// uv rotated counter-clockwise by `angle` radians about the disk centre (#V by 2).
Eigen::MatrixXd rotate_uv(const Eigen::MatrixXd& uv, double angle);

}  // namespace xparam
