// Surface side of the segmentation (thesis §3.3.1 and §3.3.2): label every face with the
// skeleton piece its vertices map to, clean the labels so that every cut boundary is a clean loop,
// then grow each part past its cuts into an overlap band and refine its boundary so that it is
// a manifold surface without degenerate boundary triangles.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "common/mesh.h"
#include "common/skeleton.h"
#include "stages/segment/face_graph.h"
#include "stages/segment/skeleton_cuts.h"

namespace xparam {

/// Per vertex: the piece of its skeleton coordinate, after `smoothing_iterations` Jacobi passes
/// of uniform Laplacian smoothing of the arc-length parameter t among neighbouring vertices of
/// the same branch (only on branches that carry a cut), so that the level line t = t_cut, which
/// becomes the cut boundary, does not follow per-vertex noise of the skeleton map.
std::vector<int> label_vertices(const Mesh& mesh, const FaceGraph& g, const Skeleton& skeleton,
                                const SkeletonPieces& pieces, int smoothing_iterations);

/// What label_faces changed, for the log.
struct LabelCleanup {
  int islands = 0;  ///< faces of non-largest components moved to a neighbouring label
  int teeth = 0;    ///< faces with two neighbours of one other label moved to it
  int rounds = 0;   ///< cleanup rounds until nothing changed
};

/// Per face: the majority label of its vertices (three different: the smallest), then cleaned
/// until stable: every label keeps only its largest edge-connected component (the other
/// components go to the neighbouring label they share most edges with) and a face with two
/// edge neighbours of the same other label takes that label (no one-triangle teeth).
std::vector<int> label_faces(const Mesh& mesh, const FaceGraph& g,
                             const std::vector<int>& vertex_label, int labels,
                             LabelCleanup* cleanup = nullptr);

/// Face labels cleaned until stable (the cleanup of label_faces, on given labels).
void clean_face_labels(const Mesh& mesh, const FaceGraph& g, std::vector<int>& face_label,
                       int labels, LabelCleanup* cleanup = nullptr);

/// Moves the boundary between the faces labelled a and b to the shortest closed edge loop that
/// goes once around the band of a- and b-faces within edge-graph distance `band` of the current
/// seam (plus every face touching the seam). "Once around" is decided topologically: the loop
/// crosses a dual arc of band faces joining the a side to the b side an odd number of times; the
/// loop is found by Dijkstra on the band's double cover (parity flips on the arc's edges) from
/// each vertex of the arc. The band's faces are then relabelled by the side of the loop they lie
/// on. Faces with (*locked)[f] set are never in the band (they keep their label). Nothing
/// changes (returns false, `why` says why) when the seam is too short, the band does
/// not join the two parts, or the loop would not separate them. `loop_length` (optional)
/// receives the new seam length.
bool snap_seam_to_shortest_loop(const Mesh& mesh, const FaceGraph& g, std::vector<int>& face_label,
                                int a, int b, double band,
                                const std::vector<char>* locked = nullptr,
                                double* loop_length = nullptr, std::string* why = nullptr);

/// Where the cores of the two parts of a cut meet on one mesh.
struct CutSeam {
  std::vector<int> vertices;  ///< vertices incident to faces of both parts (ascending)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double radius = 0;  ///< mean distance of the seam vertices to their centroid
};
/// cut_parts[c]: the two part labels of cut c.
std::vector<CutSeam> cut_seams(const Mesh& mesh, const FaceGraph& g,
                               const std::vector<int>& face_label,
                               const std::vector<std::array<int, 2>>& cut_parts);

struct GrowOptions {
  /// Per cut: how far (edge-graph geodesic distance, model units) each part grows into the other.
  std::vector<double> band_width;
  /// Every part grows at least this many rings of faces past each cut.
  int min_rings = 1;
  /// The outer boundary of each band is snapped to the shortest loop around the limb within
  /// snap * band_width of it (0: off); the part's core and first rings are kept.
  double snap = 0.5;
  /// Refinement sweeps (hole filling, degenerate-triangle removal, fan completion).
  int max_refine_iterations = 40;
};

/// One part on one mesh.
struct PartRegion {
  std::vector<int> core_faces;                 ///< ascending
  std::vector<int> faces;                      ///< core + band after refinement, ascending
  std::vector<std::vector<int>> loops;         ///< boundary loops (see boundary_loops)
  std::vector<int> loop_cut;                   ///< per loop: the cut it belongs to, or -1
  std::vector<double> loop_length;             ///< per loop: sum of edge lengths
  std::vector<Eigen::Vector3d> loop_centroid;  ///< per loop: length-weighted centroid
  FaceSetTopology topology;
  int refine_iterations = 0;
  bool refine_converged = true;
  int removed_triangles = 0;  ///< band triangles with two boundary edges dropped
  int fan_triangles = 0;      ///< triangles added to complete a fan (thesis Fig. 3.3)
  int filled_faces = 0;       ///< faces added to close holes that are not cut loops
  int snapped_bands = 0;      ///< band boundaries snapped to a shortest loop
};

/// Grows part `part` (faces labelled `part` in face_label) past each of its cuts and refines
/// its boundary (§3.3.2): band triangles with two boundary edges are dropped; where the
/// triangle belongs to the part's own core (dropping it would leave it in no part) the faces
/// around its tip are added instead, and where the part touches itself at a vertex the smaller
/// gaps of the fan are filled; complement components that are not the far side of a cut are
/// filled. cut_points: per cut, its point on this mesh's skeleton (to tell apart two loops
/// toward the same neighbour).
PartRegion grow_part(const Mesh& mesh, const FaceGraph& g, const std::vector<int>& face_label,
                     int part, const std::vector<std::array<int, 2>>& cut_parts,
                     const std::vector<CutSeam>& seams,
                     const std::vector<Eigen::Vector3d>& cut_points, const GrowOptions& options);

}  // namespace xparam
