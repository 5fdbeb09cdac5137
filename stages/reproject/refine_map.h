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
//                    + 1 / h^2 sum_i a_i (c_t |T_i (x_i - y_i)|^2 + c_n (n_i . (x_i - y_i))^2)
//           (w_e cotangent weights, s the global scale sqrt(area_T / area_S), a_i the source
//           Voronoi areas scaled by s^2, h^2 their mean, y_i the current images, n_i the normal
//           of y_i's target face and T_i the projection onto its plane): with c_t = c_n one
//           pre-factored sparse solve for the three coordinates, otherwise a few conjugate-
//           gradient steps preconditioned by it. A weak pull along the surface (c_t) lets the
//           images slide back where a part map moved them, a strong one across it (c_n) keeps
//           the solve near the surface;
//   project y_i = the closest point of the target to x_i near y_i's face (a descent over
//           neighbouring faces: cheap, and it stays on the image's sheet where another touches).
// Local strain relaxes in a few iterations; a slide spread along a whole limb costs little
// rigidity and relaxes slowly (the weaker c_t, the faster).
// A projection that jumps further than max_step mean target edges (to a touching surface: a
// tail against a rump) is not taken, and no move may flip an image triangle: the corners of a
// triangle that a move flips (by the evaluation's test) retreat halfway, and keep their images
// if that still leaves a bad triangle, so the refinement never adds a flipped triangle.
#pragma once

#include <vector>

#include "common/aabb_tree.h"
#include "common/mesh.h"

namespace xparam {

struct RefineOptions {
  /// Local-global iterations; 0 disables the refinement.
  int iterations = 15;
  /// Weight c of the pull toward the surface along it (and across it unless normal_weight is
  /// set), relative to the rigidity term (see above). A low weight lets slides relax faster.
  double surface_weight = 0.03;
  /// If > 0, the pull across the surface (along the normal of the image's target face) has
  /// this weight instead, so the images may slide along the surface while the solve stays near
  /// it; the solve is then conjugate gradients (cg_iterations, warm-started from the images,
  /// preconditioned with the isotropic system at the geometric mean of the two weights).
  double normal_weight = 1.0;
  int cg_iterations = 3;
  // Measured (means over seeds 1/2/3/7 + unshuffled, cat5k / horse / wolf / lion->cat, against
  // 0.0332 / 0.0138 / 0.0091 / 0.0342 without the refinement):
  //   isotropic 0.3, 10 iterations:               0.0278 / 0.0117 / 0.0066 / 0.0303
  //   isotropic 1, 5 / 10 / 20 iterations: cat5k 0.0298 / 0.0288 / 0.0278
  //   0.03 + normal 1, 10 iterations, cg 10:      0.0261 / 0.0112 / 0.0040 / 0.0316
  //   ... cg 5:                                   0.0265 / 0.0107 / 0.0043 / 0.0314
  //   0.03 + normal 1, 15 iterations, cg 3:       0.0264 / 0.0105 / 0.0043 / 0.0306 (default)
  //   0.03 + normal 3, 10 iterations, cg 5:       0.0266 / 0.0109 / 0.0047 / 0.0303
  // The default costs about 1 s on the 19k-vertex horse (isotropic 10 iterations: 0.6 s).
  /// The refinement assumes a nearly fold-free map: with more than this fraction of the image
  /// triangles flipped or collapsed it is skipped (tosca david0->david1 has 1.6 % flipped after
  /// the untangling; refining it anyway made its reproject 10.0 -> 13.6 s, median of 3, for a
  /// 2.7 % lower ARAP energy and 1719 -> 1714 flipped triangles).
  double max_bad_fraction = 0.01;
  /// Anderson acceleration (Walker & Ni 2011) of the iteration images -> solve: the number of
  /// earlier iterations mixed in (0: plain iterations). A mixed step is kept only if the ARAP
  /// energy drops (otherwise the plain one is taken and the history restarts). Measured: m = 5
  /// reaches the plain 15 iterations' energy in 7 and, with 10 iterations, about their accuracy
  /// for ~10 % less reproject time on the horse; the error keeps falling with more iterations
  /// either way, so it is off by default.
  int anderson = 0;
  /// A move that turns a face bad is first halved (its corners retreat halfway toward their old
  /// images, re-projected) and undone only if a face is still bad. Measured over shuffle seeds
  /// 1/2/3/7 (mean of means, wolf / horse / cat5k / cat->lion / lion->cat): 0.0041 / 0.0106 /
  /// 0.0262 / 0.0272 / 0.0302 against 0.0043 / 0.0108 / 0.0265 / 0.0279 / 0.0306 without, worst
  /// cat->lion p95 0.055 against 0.064, flips 4 / 0 / 0 / 0 / 1 against 4 / 0 / 0 / 0 / 2, for
  /// about 5 % more reproject time on the horse.
  bool half_steps = true;
  /// A vertex's image moves at most this many mean target edge lengths per iteration.
  double max_step = 2.0;
  /// 0: all cores (the result does not depend on it). Not a parameter of xparam-reproject:
  /// run_reproject sets it from ReprojectOptions::threads.
  int threads = 0;
};

struct RefineStats {
  int iterations = 0;
  double energy_before = 0;  ///< ARAP energy of the input images, relative to the source area
  double energy_after = 0;   ///< ... of the output images
  double mean_move = 0;      ///< mean distance an image moved, in mean target edge lengths
  double max_move = 0;
  int rejected_jumps = 0;  ///< projections not taken (over all iterations)
  int reverted = 0;  ///< moves halved or undone because they flipped a triangle (all iterations)
  int bad_before = 0;      ///< flipped or zero-area image triangles of the input
  int bad_after = 0;       ///< ... of the output (never more than bad_before)
  int anderson_rejected = 0;  ///< accelerated steps replaced by plain ones (energy went up)
  bool skipped = false;    ///< not run: more than max_bad_fraction were bad (energies left 0)
};

/// source: the source mesh; target: the target mesh and tree its AABB tree; images: one point
/// on the target per source vertex (#Vs), updated in place. flipped (optional): if it holds #F
/// flags on entry, they are taken as flipped_image_faces of the input images instead of being
/// recomputed; on return it holds those of the output (as untangle_map's). The result does not
/// depend on whether they were given.
RefineStats refine_map(const RefineOptions& options, const Mesh& source, const Mesh& target,
                       const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                       std::vector<ClosestPoint>& images, std::vector<char>* flipped = nullptr);

}  // namespace xparam
