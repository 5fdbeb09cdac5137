// Level-set curve skeleton: the Reeb graph of the geodesic distance from one source vertex
// (Lazarus & Verroust 1999, "level set diagrams"), an alternative to the mean-curvature-flow
// contraction of mcf_skeleton.h. Its RawSkeleton goes through the same finalize_skeleton.
//
// Method
//  1. Geodesic distance f from a source vertex by fast marching on the triangles (Kimmel &
//     Sethian 1998: a vertex is updated from two known corners of a face by unfolding the face,
//     or along an edge when the characteristic does not cross the face; values are clamped to be
//     no smaller than the corners they come from, so every vertex but the source has a neighbour
//     with a value not above its own and no spurious minimum appears). O(V log V).
//  2. The source (`source`). A source at a limb tip makes that tip a terminal and the root
//     levels small caps at the tip, but features close to the source are missed (they are
//     reached "on the way" and are no maxima: a triceratops' beak with the source on a brow
//     horn). "longest_limb" (default): a pilot diagram from the vertex farthest from vertex 0
//     (an extremity, but sometimes a blunt point such as a horse's cheek), then the final
//     diagram from the tip (largest-distance vertex) of the pilot's terminal with the longest
//     branch: the most isolated limb tip (tail of the triceratops, wolf, cow; a hoof of the
//     horse), far from the other features. "farthest": the pilot alone (plain Lazarus &
//     Verroust). "centre": the vertex minimising the largest distance to four farthest-point
//     samples, every limb end being a maximum; the chain of growing discs around it is merged
//     into the first junction, which on stocky bodies swallows the whole trunk into one hub
//     node (worse on the examples; kept for comparison).
//  3. Levels of width h: band b = { x : b h <= f(x) < (b+1) h }. The band regions are computed
//     exactly on the piecewise-linear f: a face meets the bands between its lowest and highest
//     corner band; two faces' pieces of band b join when their shared edge meets band b; a
//     piece of band b and a piece of band b+1 of the same face touch along the level line
//     f = (b+1) h. Every connected band region becomes a node, touching regions an edge. This is
//     the exact level-set diagram of the PL function, so for a genus-0 surface it is a tree
//     (checked: E = N - 1, else AlgorithmError), with g independent cycles at most for genus g.
//  4. Regions that contain no vertex (a band thinner than the faces it crosses) are merged into
//     their lower neighbour. Every vertex belongs to the region of its band that contains it;
//     vertices of a region that are not joined to its largest vertex cluster through mesh edges
//     inside the region are handed to the neighbouring node they touch most, so every node's
//     vertex set is edge-connected on the surface.
//  5. Node positions: area-weighted centroid of the node's band region (the clipped face
//     pieces), i.e. the centre of a surface ring across a limb, inside tubular parts.
// Deterministic: ties are broken by index everywhere (heap keys (value, vertex), union-find
// keeps the smaller root, nodes are numbered by (band, smallest vertex)). Cost: 3 fast marchings
// and 2 diagrams, O(V log V + F (1 + edge / h)); about 0.04 s of CPU for 20k vertices.
//
// Raw output, not simplified: small genuine maxima of the distance (ears, teats, lips, the
// free end of a trunk past the last limb, the far side of a ball-shaped hub) are terminals with
// short branches; finalize_skeleton prunes them. Features whose persistence is about one level
// (h) appear or not depending on where the level boundaries fall, so two poses of one shape
// agree on the long limbs but may differ by such small branches.
#pragma once

#include <string>

#include "common/json_io.h"
#include "common/mesh.h"
#include "stages/skeletonize/raw_skeleton.h"

namespace xparam {

struct LevelSetSkeletonOptions {
  /// Level width h as a fraction of sqrt(surface area) (0.02 gives 40-80 levels from the source
  /// to the farthest point on the example animals and humans).
  double band_width = 0.02;
  /// Lower bound of h in mean edge lengths (coarse meshes get wider levels, so that a level's
  /// vertices stay mostly edge-connected). Either bound may be 0, not both.
  double min_band_edges = 1.5;
  /// Source choice (see the header comment): "longest_limb" (tip of the longest limb of a pilot
  /// diagram from the vertex farthest from vertex 0), "farthest" (that farthest vertex: plain
  /// Lazarus-Verroust) or "centre" (geodesic centre, root chain merged into the first junction).
  std::string source = "longest_limb";
  /// If >= 0, this vertex is the source (overrides `source`).
  int source_vertex = -1;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(LevelSetSkeletonOptions, band_width, min_band_edges, source,
                                   source_vertex)

/// What compute_levelset_skeleton did (for logs and tests).
struct LevelSetSkeletonStats {
  int source_vertex = -1;
  int pilot_source_vertex = -1;  ///< "longest_limb": source of the pilot diagram
  double band_width = 0;         ///< h in model units
  int levels = 0;                ///< number of bands, floor(max f / h) + 1
  double max_distance = 0;       ///< max f
  int band_regions = 0;          ///< connected band regions before merging
  int empty_regions = 0;         ///< regions without a vertex, merged into a neighbour
  int moved_vertices = 0;        ///< vertices handed to a neighbour for vertex-set connectivity
  int root_merged = 0;           ///< nodes of the root chain merged (source "centre")
  int genus = 0;                 ///< from the Euler characteristic (closed meshes)
  int cycles = 0;                ///< E - N + 1 of the result
};

/// Level-set skeleton of `mesh` (connected triangle mesh, normally closed; V #V by 3, F #F by
/// 3). Every vertex gets a node (vertex_node); node positions are region centroids; edges join
/// nodes of adjacent levels. Throws InvalidInputError("compute_levelset_skeleton", ...) for bad
/// options, an empty mesh, unreferenced vertices or several components, and AlgorithmError if a
/// closed genus-0 mesh does not give a tree (should not happen).
RawSkeleton compute_levelset_skeleton(const Mesh& mesh, const LevelSetSkeletonOptions& options,
                                      LevelSetSkeletonStats* stats = nullptr);

/// Fast-marching geodesic distance from `source` to every vertex (+infinity where unreachable),
/// as used by compute_levelset_skeleton. Exposed for tests.
Eigen::VectorXd levelset_geodesic_distance(const Mesh& mesh, int source);

}  // namespace xparam
