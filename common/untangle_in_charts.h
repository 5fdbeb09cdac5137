// Untangling of a surface map in local planar charts of the target.
//
// The flipped image triangles of a map come in small clusters (an ear tip, a crease, a rough
// stretch of a former part boundary). For each cluster the source vertices of its flipped
// faces, grown by a few rings, are freed; the ring of source vertices around them stays fixed.
// The target faces under all their images (grown by a few rings, holes filled) form a region
// that is usually a topological disk: it is flattened onto the unit disk with mean-value
// weights (Floater 2003; a bijection, since the circle is convex). In that chart the map of the
// cluster is a planar triangulation with a fixed boundary, and untangling it is planar mesh
// untangling: every free vertex of an inverted triangle is moved into the kernel of its
// one-ring polygon (the intersection of the half-planes left of its link edges, shrunk by a
// margin so the new triangles are not slivers), Gauss-Seidel, until no triangle is inverted.
// If that stalls, the free vertices are re-solved as mean-value averages of their neighbours
// (source weights: a Tutte embedding of the cluster inside its fixed ring) and the kernel
// passes run again. The chart positions map back to the target through the chart's
// triangulation. A cluster's new images are kept only if they leave fewer flipped image
// triangles, by the same 3D test the evaluation uses, than before, and moves no image far;
// clusters whose region is not
// a disk (it wraps around a limb) are skipped and left to the next step.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "common/aabb_tree.h"
#include "common/mesh.h"
#include "common/untangle_geometry.h"

namespace xparam {

struct ChartUntangleOptions {
  /// Attempts; attempt k frees the flipped faces' vertices grown by rings + k * ring_step
  /// rings (clusters still flipped after an attempt grow in the next). 0 disables the step.
  int attempts = 4;
  /// Source rings around the flipped faces freed in the first attempt ...
  int rings = 1;
  /// ... and the growth per attempt.
  int ring_step = 2;
  /// Target-face rings added around the faces under the cluster's images.
  int target_rings = 2;
  /// Gauss-Seidel passes of kernel projection per chart.
  int kernel_passes = 30;
  /// The kernel is shrunk so every new triangle has a height of at least this fraction of its
  /// link edge (retried with a tenth of it, then none, when the kernel comes out empty).
  double margin = 0.1;
  /// Gauss-Seidel sweeps of the Tutte re-solve of a cluster the kernel passes leave tangled.
  int tutte_sweeps = 100;
  /// When the kernel passes and the Tutte solve leave inverted triangles (a notch in the fixed
  /// ring leaves a free vertex no kernel), their fixed corners are freed and the chart is
  /// untangled again, up to this many times.
  int growth_steps = 6;
  /// Where kernel projection and Tutte leave a chart tangled, minimise a foldover-free
  /// distortion energy of the cluster in the chart (untangle_planar) before growing it.
  bool optimise = true;
  /// ... but not when more chart triangles than this are inverted (on the CGAL example pairs
  /// such calls never came out fold-free and took 5-14 million triangle evaluations each).
  int optimise_max_inverted = 300;
  /// Work limit of the energy minimisations of one call, all charts together: triangle energy
  /// evaluations per vertex of the larger mesh.
  int optimise_budget = 500;
  /// Passes of surface-aware relocation inside the chart (the flip test on the target surface
  /// can fail where the chart is fine: image triangles that span a sharp crease).
  int relocation_passes = 4;
  /// A chart's result is rejected if it moves any image further than this many mean target
  /// edge lengths (untangling a fold is a local repair; a long move is a wrong one: it relocates
  /// an ear tip rather than unfolding it).
  double max_move = 3.0;
  /// Work budget: kernel computations (the unit of the step's cost; a Tutte sweep over n free
  /// vertices counts n / 8) per vertex of the larger mesh. When it is spent no further cluster
  /// is started. Bounds the time on maps with very many folds.
  int work_budget = 100;
  /// Clusters with more free vertices than this are skipped (left to the next step).
  int max_cluster_vertices = 20000;
};

struct ChartUntangleStats {
  int flipped_before = 0;         ///< flipped (or zero-area) image triangles before
  int flipped_after = 0;          ///< ... after
  int clusters = 0;               ///< cluster charts tried, over all attempts
  int accepted = 0;               ///< ... whose result was kept
  int skipped_not_disk = 0;       ///< ... skipped because the target region was not a disk
  int stuck_in_chart = 0;         ///< ... whose chart triangulation could not be untangled
  int worse_in_3d = 0;            ///< ... untangled in the chart but not fewer flips on the surface
  int moved_too_far = 0;          ///< ... fewer flips, but a vertex moved further than max_move
  int optimised = 0;              ///< charts handed to the energy minimisation (untangle_planar)
  int optimised_untangled = 0;    ///< ... that came out fold-free
  int moved_vertices = 0;         ///< vertices whose image changed
  long long work = 0;             ///< work spent (see ChartUntangleOptions::work_budget)
  bool budget_exhausted = false;  ///< stopped because the work budget was spent
};

/// source: the source mesh (its geometry gives the mean-value weights); target: the target mesh
/// and tree its AABB tree; target_normals: #F(target) by 3 unit face normals; images: one point
/// on the target per source vertex (#Vs), updated in place. geometry (optional): built from the
/// same meshes and shared with the other untangling steps (built here if null). flipped
/// (optional, #F): flipped_image_faces of the input images, if the caller has them. The result
/// does not depend on whether either is given.
ChartUntangleStats untangle_in_charts(const ChartUntangleOptions& options, const Mesh& source,
                                      const Mesh& target, const AabbTree& tree,
                                      const Eigen::MatrixXd& target_normals,
                                      std::vector<ClosestPoint>& images,
                                      const UntangleGeometry* geometry = nullptr,
                                      const std::vector<char>* flipped = nullptr);

}  // namespace xparam
