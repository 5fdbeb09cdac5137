// Refinement of a surface map by as-rigid-as-possible relaxation on the target surface.
//
// The stitched map is continuous and nearly fold-free but carries the errors of its parts: a
// part's disk map slides features along a limb (a face toward the neck where the two skeletons'
// tips are retracted by different amounts), and the part boundaries are stretched. Where the
// two shapes are near-isometric the true map is locally rigid, so lowering the map's ARAP
// energy (Sorkine & Alexa 2007, one rotation per source triangle) while keeping the images on
// the target surface moves it toward the truth. Each iteration is local-global with a surface
// term (an ICP-like point-to-closest-point pull):
//   local   R_t = the rotation that best maps source triangle t's edges onto its image's;
//   global  minimise sum_t sum_edges w_e |(x_i - x_j) - s R_t (v_i - v_j)|^2
//                    + c / h^2 sum_i a_i |x_i - y_i|^2
//           (w_e cotangent weights, s the global scale sqrt(area_T / area_S), a_i the source
//           Voronoi areas scaled by s^2, h^2 their mean, y_i the current images), one
//           pre-factored sparse solve for the three coordinates;
//   project y_i = the closest point of the target to x_i near y_i's face (a descent over
//           neighbouring faces: cheap, and it stays on the image's sheet where another touches).
// Local strain relaxes in a few iterations; a slide spread along a whole limb costs little
// rigidity and, held by the surface pull, relaxes slowly (a low weight speeds it up).
// A projection that jumps further than max_step mean target edges (to a touching surface: a
// tail against a rump) is not taken, and no move may flip an image triangle: the corners of a
// triangle that a move flips (by the evaluation's test) keep their images, so the refinement
// never adds a flipped triangle.
#pragma once

#include <vector>

#include "common/aabb_tree.h"
#include "common/mesh.h"

namespace xparam {

struct RefineOptions {
  /// Local-global iterations; 0 disables the refinement. Measured on the development pairs
  /// (5 runs each): 5, 10, 20 iterations at surface_weight 1 gave cat0->cat1 (5k) means of
  /// 0.0298, 0.0288, 0.0278 against 0.0332 without; 10 iterations cost about 0.5 s on 19k vertices.
  int iterations = 10;
  /// Weight c of the pull toward the surface, relative to the rigidity term (see above). A low
  /// weight lets smooth (long) slides relax faster: at 0.3 and 10 iterations the means were
  /// cat5k 0.0278, horse 0.0117, wolf 0.0066 (1: 0.0288, 0.0124, 0.0072; 0.1: 0.0291, 0.0111,
  /// 0.0062, but lion->cat 0.0315 against 0.0303 at 0.3).
  double surface_weight = 0.3;
  /// A vertex's image moves at most this many mean target edge lengths per iteration.
  double max_step = 2.0;
  int threads = 0;  ///< 0: all cores (the result does not depend on it)
};

struct RefineStats {
  int iterations = 0;
  double energy_before = 0;  ///< ARAP energy of the input images, relative to the source area
  double energy_after = 0;   ///< ... of the output images
  double mean_move = 0;      ///< mean distance an image moved, in mean target edge lengths
  double max_move = 0;
  int rejected_jumps = 0;  ///< projections not taken (over all iterations)
  int reverted = 0;        ///< moves undone because they flipped a triangle (over all iterations)
  int bad_before = 0;      ///< flipped or zero-area image triangles of the input
  int bad_after = 0;       ///< ... of the output (never more than bad_before)
};

/// source: the source mesh; target: the target mesh and tree its AABB tree; images: one point
/// on the target per source vertex (#Vs), updated in place.
RefineStats refine_map(const RefineOptions& options, const Mesh& source, const Mesh& target,
                       const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                       std::vector<ClosestPoint>& images);

}  // namespace xparam
