// Untangling of a surface map: removes flipped image triangles by smoothing the map locally
// around them, on the target surface (each moved vertex is re-projected onto it).
//
// A map that is fold-free in every part's disk domain can still have image triangles whose
// chord (the flat triangle through the three image points) faces against the target surface:
// where a source triangle straddles a sharp target crease (ear tips, eyelids, hooves), or where
// the smoothed part boundaries are rough. Each round finds the flipped faces, takes their
// vertices plus a few rings, and moves every one of them to the mean-value average of its
// neighbours' images, re-projected onto the target. Rounds grow the neighbourhood of faces that
// stay flipped. Vertices of faces that smoothing leaves flipped are then relocated one at a
// time: among candidate images (the smoothed one, and the corners and centroids of the target
// faces within a few rings of the current image) the one that leaves the fewest incident image
// triangles flipped, ties going to the one closest to the mean-value average of its neighbours.
// Relocation only changes a vertex's incident triangles and never increases their flips. The
// state with the fewest flips is kept, so the step never makes a map worse by its own measure.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "common/aabb_tree.h"
#include "common/mesh.h"
#include "common/untangle_in_charts.h"

namespace xparam {

struct UntangleOptions {
  /// Last step: planar untangling in local charts of the target (untangle_in_charts.h) of what
  /// the smoothing and relocation rounds below leave.
  ChartUntangleOptions chart;
  /// Rounds of (find flipped faces, smooth around them); 0 disables the step.
  int max_rounds = 60;
  /// Rings of vertices around the flipped faces smoothed in the first round.
  int rings = 1;
  /// The ring count grows by one every this many rounds (while faces stay flipped) ...
  int grow_every = 6;
  /// ... up to this many rings.
  int max_rings = 6;
  /// Gauss-Seidel passes over the smoothed vertices per round.
  int passes = 3;
  /// Target-face rings around a vertex's current image searched for relocation candidates.
  int search_rings = 2;
  /// ... more where the vertex's image edges are longer than the target's mean edge (a coarse
  /// source on a fine target): as many rings as its mean image edge spans, up to this.
  int max_search_rings = 6;
  /// Where a vertex's image edges are shorter than the target's mean edge, also try short moves
  /// toward each neighbour's image and toward the average (steps below a target face).
  bool fine_candidates = true;
  /// Relocation candidates evaluated per vertex (the nearest to the neighbours' average).
  int max_candidates = 96;
  /// Work budget: flip tests (one closest-point query each) per vertex, over the whole
  /// step; when it is spent the step stops with the best state so far. Bounds the time on maps
  /// with many folds (measured about 0.3 us per test).
  int query_budget = 100;
  /// ... per vertex of the larger mesh, and at least this many in all.
  long long min_query_budget = 2000000;
  /// Stop after this many rounds without a new lowest flip count.
  int patience = 4;
  /// Passes at most: the rounds are run again from the result (without the chart step) while
  /// the flips drop; the outcome is sensitive to its starting state, so a new pass often
  /// removes more (CGAL cow->bull 39 -> 26 flips, camel->cow 106 -> 50) ...
  int repeats = 3;
  /// ... but only when at most this fraction of the source triangles is still flipped after
  /// the first pass (with more, a pass costs much and rarely helps: david0->david1 has 2.2 %
  /// left, and repeating took its reproject from 12.0 to 33.4 s).
  double repeat_max_fraction = 0.01;
  /// Joint relocation (relocate_corners_jointly): candidates per corner of a flipped face for
  /// the moves of two corners together ...
  int joint_candidates = 16;
  /// ... and for the moves of all three.
  int joint_triple_candidates = 8;
  /// Rounds of plateau moves of the corners' neighbours (toward their averages, adding no bad
  /// face) between joint searches, while the face stays flipped.
  int joint_plateau_rounds = 4;
  /// Sweeps over the flipped faces (0: off); they stop when a sweep fixes none.
  int joint_sweeps = 3;
  /// Not run on maps with more flipped faces than this (a last resort for a few stubborn
  /// folds: 10-30 ms each on the CGAL example pairs).
  int joint_max_faces = 200;
};

struct UntangleStats {
  int flipped_before = 0;         ///< flipped image triangles of the input map
  ChartUntangleStats chart;       ///< the chart step's own counts
  int flipped_after = 0;          ///< ... of the output map
  int rounds = 0;                 ///< rounds run
  int moved_vertices = 0;         ///< vertices whose image the output changed
  int relocated = 0;              ///< relocation moves accepted
  bool budget_exhausted = false;  ///< stopped because UntangleOptions::query_budget was spent
  int passes = 0;                 ///< passes run (see UntangleOptions::repeats)
};

struct JointRelocationStats {
  int flipped_before = 0;  ///< flipped image triangles before (the evaluation's count)
  int flipped_after = 0;   ///< ... after
  int moves = 0;           ///< vertex moves accepted
  long long queries = 0;   ///< flip tests and closest-point queries spent
};

/// Last resort for the flipped image triangles the untangling leaves, where no single corner can
/// move to unfold a triangle (two corners whose images swapped places; a triangle wrapped around
/// a sharp crease): for each flipped face, its corners are moved two at a time, then all three,
/// among their relocation candidates (as in the relocation rounds, plus the target's own
/// corners and edge midpoints), and the assignment leaving the fewest bad (flipped or zero-area)
/// image triangles around the corners is taken, ties going to the one nearest the corners'
/// mean-value averages. While the face stays flipped, the corners' neighbours then move toward
/// their own averages where that adds no bad triangle around them, and the joint search runs
/// again (joint_plateau_rounds times). The face's neighbourhood keeps the result only if it has
/// fewer bad triangles than before, so the step never increases them. CGAL example pairs:
/// cow->bull 10 -> 6 flipped, triceratops->diplodocus 9 -> 8, homer->man 28 -> 20, camel->cow
/// 28 -> 19; the tosca horse's ear-tip folds (1-2) stay.
/// Arguments as for untangle_map (`flipped` only read).
JointRelocationStats relocate_corners_jointly(const UntangleOptions& options, const Mesh& source,
                                              const Mesh& target, const AabbTree& tree,
                                              const Eigen::MatrixXd& target_normals,
                                              std::vector<ClosestPoint>& images,
                                              const std::vector<char>* flipped = nullptr,
                                              const UntangleGeometry* geometry = nullptr);

/// source: the source mesh (its geometry gives the mean-value weights); target: the target mesh
/// and tree its AABB tree; target_normals: #F(target) by 3 unit face normals; images: one point
/// on the target per source vertex (#Vs), updated in place. flipped (optional): if it holds #F
/// flags on entry, they are taken as flipped_image_faces of the input images instead of being
/// recomputed (a full-map test; the caller often has them); on return it holds those of the
/// output. geometry (optional): UntangleGeometry of the same meshes, shared between calls
/// (built inside, when needed, if null). The result does not depend on whether either is given.
UntangleStats untangle_map(const UntangleOptions& options, const Mesh& source, const Mesh& target,
                           const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                           std::vector<ClosestPoint>& images, std::vector<char>* flipped = nullptr,
                           const UntangleGeometry* geometry = nullptr);

}  // namespace xparam
