// Part-boundary smoothing (thesis §3.5): stitches the per-part maps into one continuous map.
#pragma once

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <string>
#include <vector>

#include "common/aabb_tree.h"
#include "common/json_io.h"
#include "common/mesh.h"
#include "common/partmap_io.h"
#include "common/parts.h"
#include "common/smoothed_io.h"

namespace xparam {

/// The images one part pair gives its source vertices.
struct PartImages {
  std::vector<int> vertices;             ///< global source vertex ids
  std::vector<int> target_face;          ///< per vertex: global target face, -1 = no image
  std::vector<Eigen::Vector3d> bary;     ///< per vertex: barycentric coordinates in that face
};

struct SmoothOptions {
  /// w_h of eq. 3.20: weight of the hint positions against the mean-value shape term.
  double hint_weight = 4.0;
  /// Rings of vertices with a single image added around each overlap band and around vertices
  /// without an image, so that the solve blends into the part interiors (their own image
  /// serves as hint). 0 = only the overlap bands and the vertices without image are solved.
  int grow_rings = 1;
};

/// How each source vertex got its final (pre-projection) position.
enum class SmoothStatus : int {
  kPartImage = 0,    ///< in one part only: that part's image, unchanged
  kBlended = 1,      ///< in an overlap band or grown ring: solved, pulled toward its hint
  kFilled = 2,       ///< had no image: solved from the mean-value shape term alone
};

struct SmoothResult {
  Eigen::MatrixXd position;              ///< #Vs by 3 deformed positions (near the target)
  std::vector<SmoothStatus> status;      ///< per source vertex
  int regions = 0;                       ///< connected free regions solved
  double max_hint_residual = 0;          ///< max |x - hint| over hinted vertices
};

/// Stitches part images. S, T: source and target meshes; seg: the segmentation; images: one
/// entry per part (images[k] for seg.parts[k]); W: #Vs by #Vs row-normalised positive
/// mean-value weights of the source mesh (eq. 3.16). Throws AlgorithmError naming the part when
/// a region without image has no constrained neighbour. target_tree (optional): an AABB tree of
/// T, if the caller has one (built here otherwise).
SmoothResult smooth_part_boundaries(const Mesh& S, const Mesh& T, const Segmentation& seg,
                                    const std::vector<PartImages>& images,
                                    const Eigen::SparseMatrix<double>& W,
                                    const SmoothOptions& options,
                                    const AabbTree* target_tree = nullptr);

json smooth_options_to_json(const SmoothOptions& o);

/// The stage: images from the relaxed part maps, mean-value weights of S, then
/// smooth_part_boundaries. Checks that `maps` belongs to `seg` and the meshes.
SmoothedPositions run_smooth(const SmoothOptions& options, const Mesh& S, const Mesh& T,
                             const Segmentation& seg, const PartMapSet& maps);

}  // namespace xparam
