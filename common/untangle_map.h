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

/// source: the source mesh (its geometry gives the mean-value weights); target: the target mesh
/// and tree its AABB tree; target_normals: #F(target) by 3 unit face normals; images: one point
/// on the target per source vertex (#Vs), updated in place.
UntangleStats untangle_map(const UntangleOptions& options, const Mesh& source, const Mesh& target,
                           const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                           std::vector<ClosestPoint>& images);

}  // namespace xparam
