// Stage 3 of the pipeline (thesis §3.3, and the matching points of §3.4.1): consistent
// segmentation of the source and target meshes into part pairs that can each be embedded on a
// disk, with overlapping boundaries and matched points on the open boundary loops.
//
// Method
//  1. Filtering (§3.3.1). Terminal paths of the source skeleton that belong to local structure
//     (ears, mouth, horns, toes) are filtered, one at a time, shortest first, while more than two
//     terminals remain (see filter_skeleton): a terminal path is filtered when its length is below
//     min_terminal_length * D or its vertex share below min_terminal_share, or when its tip has no
//     matched partner on the target (drop_unmatched), or the partner's terminal path is itself
//     filtered on the target by the same size rule. The surface of a filtered path stays with the
//     path it hangs from.
//  2. Cuts. Every main path of the filtered skeleton (chain of branches between its feature
//     nodes) is cut at arc length cut_position * length from its inner end (the junction end of a
//     terminal path; for a path between junctions, the end of smaller eccentricity, i.e. closer to
//     the skeleton's centre). Paths between junctions shorter than min_internal_length * D are not
//     cut (their junctions form one hub). A cut that would fall within hub_clearance node radii
//     of a node inside the path where filtered branches hang (a head's junction with its ears
//     and jaw) moves off it toward the inner end (see move_cut_off_hubs), so a hub is never
//     split between two parts. A path that returns to its start is cut at 1/3 and 2/3.
//     Each cut is transferred to the target skeleton through match.source_to_target (the two
//     bracketing nodes' images, interpolated when they lie on one target branch).
//  3. Pieces. Each skeleton, split at its cut points, falls into pieces (one per feature node of
//     the filtered source skeleton: a terminal's outer half-path, a junction's hub). Target pieces
//     are identified with source pieces by the cuts that bound them (a tree's piece is determined
//     by its incident cuts), ties (two pieces, one cut) by where the source nodes map. A cut that
//     does not separate the target skeleton the way it separates the source one is dropped, as is
//     a cut next to a part with fewer than min_part_faces core faces on either mesh.
//  4. Surfaces. A vertex belongs to the piece its skeleton coordinate (branch, t) lies in; t is
//     smoothed first (boundary_smoothing Jacobi passes among neighbours on the same branch),
//     faces take the majority label of their vertices, and labels are cleaned until stable
//     (largest edge-connected component per label kept, the other components handed to the
//     neighbouring label they share most edges with; one-face teeth flipped), so a cut boundary
//     is the level line of the smoothed t: a loop around the limb. On a mesh with long or
//     irregular triangles that edge path zig-zags, so each seam is then snapped to the shortest
//     edge loop going once around the band of faces within cut_snap * (seam radius) of it
//     (topological test: odd crossing number with a dual arc across the band; see
//     snap_seam_to_shortest_loop). Triangles are never split: the map downstream is per original
//     vertex and face. The labelled faces are the parts' core faces; they partition the mesh.
//  5. Overlap (§3.3.2). Each part grows past each of its cuts by overlap * (seam radius) of
//     edge-graph geodesic distance (at least overlap_min_rings rings of faces), never past the
//     middle of the neighbour toward its next cut, so adjacent parts share a band of about twice
//     that width; the band's outer boundary is snapped to a shortest loop within half the band
//     width (never giving up the core or the first ring). Then the boundary is refined: band
//     triangles with two boundary edges are dropped; where the triangle belongs to the part's
//     own core (dropping it would leave it in no part) the fan around its tip is added instead
//     (Fig. 3.3), as are the smaller gaps where the part touches itself at a vertex; holes that
//     are not the far side of a cut are filled.
//  6. Disk topology. Every part must be one component of genus 0 (else AlgorithmError naming
//     the part). Exactly one boundary loop is open: the loop of the part's cut with the longest
//     loops (source and target loop lengths relative to their mesh's bounding-box diagonal,
//     summed), so both meshes open the same cut; the other loops are closed by the embedding with
//     a fan over a temporary vertex.
//  7. Matching points (§3.4.1, Fig. 3.6), automatic: at the open cut, the reference direction
//     points from the cut point toward the nearest (skeleton-geodesically, on the source) matched
//     feature node of the filtered skeleton that is not an end of the cut's own path and lies at
//     least 30 degrees off the skeleton tangent on both skeletons, projected into the cut plane
//     (normal = skeleton tangent at the cut). The same feature pair gives the target direction, so
//     both are defined by the skeletons alone and rotate with the shape. The matching point is the
//     open-loop vertex whose direction from the loop centroid, projected into the cut plane, is
//     closest to the reference; with matching_points = 2 a second one opposite it. Fallbacks when
//     no candidate is 30 degrees off: the best-conditioned one if more than about 9 degrees off,
//     then the same search over every matched pair, then (no skeleton reference at all, e.g. a
//     capsule) the loop vertex farthest from the loop's centroid on each side. A user file
//     (UserMatchingPoints) replaces the automatic points of the parts it names.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/mesh.h"
#include "common/parts.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"

namespace xparam {

struct SegmentOptions {
  /// Terminal paths shorter than this fraction of the skeleton's extent D are filtered.
  double min_terminal_length = 0.1;
  /// Terminal paths carrying less than this fraction of the mesh's vertices are filtered.
  double min_terminal_share = 0.01;
  /// Filter source terminal paths whose tip has no matched target partner (or whose partner's
  /// terminal path is filtered on the target).
  bool drop_unmatched = true;
  /// Paths between two junctions shorter than this fraction of D are not cut.
  double min_internal_length = 0.06;
  /// Where each main path is cut, as a fraction of its length from its inner end (0.5: centre).
  double cut_position = 0.5;
  /// A cut closer than this many node radii (along the path) to a node inside the path where
  /// filtered branches hang is moved off it toward the path's inner end, so a hub (a head with
  /// its ears and jaw) is never split between two parts; 0 disables.
  double hub_clearance = 1.0;
  /// Jacobi passes smoothing the skeleton parameter t before the cut level line is taken.
  int boundary_smoothing = 10;
  /// Each cut boundary then moves to the shortest edge loop around the cut axis within this
  /// distance of it (relative to the seam's mean radius; at least two mean edge lengths);
  /// 0 keeps the level line.
  double cut_snap = 0.3;
  /// How far each part grows past a cut, relative to the mean radius of the cut's seam loop.
  double overlap = 0.25;
  /// ... but at least this many rings of faces.
  int overlap_min_rings = 1;
  /// A part with fewer core faces than this on either mesh is merged into a neighbour.
  int min_part_faces = 30;
  /// Automatic matching points per open loop (1 or 2).
  int matching_points = 1;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SegmentOptions, min_terminal_length, min_terminal_share,
                                   drop_unmatched, min_internal_length, cut_position, hub_clearance,
                                   boundary_smoothing, cut_snap, overlap, overlap_min_rings,
                                   min_part_faces, matching_points)

/// One user matching point: a part and, on each side, a vertex id or a 3D point. Either is
/// snapped to the nearest vertex (Euclidean) of that part's open boundary loop.
struct UserMatchingPoint {
  int part = -1;
  int source_vertex = -1, target_vertex = -1;
  bool has_source_point = false, has_target_point = false;
  Eigen::Vector3d source_point = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_point = Eigen::Vector3d::Zero();
};

/// The user matching-point file:
///   {"points": [{"part": 3, "source_vertex": 120, "target_vertex": 988},
///               {"part": 3, "source_point": [x, y, z], "target_point": [x, y, z]},
///               {"part": 1, "source_vertex": 5, "target_point": [x, y, z]}]}
/// (an optional "schema": "xparam.matching_points/1" is accepted). At most two points per part;
/// the points of a part replace all of its automatic ones (origin "user").
struct UserMatchingPoints {
  std::vector<UserMatchingPoint> points;
  std::string path;  ///< file the points came from, for messages
};

/// Parses and validates the shape of the file (part and vertex ids are checked against the
/// segmentation and the meshes by run_segment). Throws InvalidInputError(path, ...).
UserMatchingPoints user_matching_points_from_json(const json& doc, const std::string& path);

/// What run_segment did, for the log and the provenance.
struct SegmentReport {
  std::vector<int> filtered_tips;  ///< source terminal nodes whose paths were filtered
  int main_paths = 0;
  std::vector<int> dropped_cuts;  ///< source nodes of cuts dropped as inconsistent
  int band_triangles_removed = 0;
  int fan_triangles_added = 0;
  json to_json() const;
};

/// Segments both meshes consistently. source/target: the repaired meshes the skeletons were
/// computed on; ss/ts: their skeletons; match: ss -> ts correspondence; user: optional matching
/// points (null: automatic only). Throws InvalidInputError("run_segment" or user->path, ...) for
/// inconsistent inputs (array sizes, bad user points) and AlgorithmError("run_segment: ...") when
/// no valid segmentation exists (e.g. a part with a handle, naming the part).
Segmentation run_segment(const SegmentOptions& options, const Mesh& source, const Mesh& target,
                         const Skeleton& ss, const Skeleton& ts, const SkeletonMatch& match,
                         const UserMatchingPoints* user, SegmentReport* report = nullptr);

/// Per-vertex colours for inspection (#V by 3) of `mesh` (the source mesh if source_side, else
/// the target): each part's categorical colour; vertices in several parts (the overlap bands)
/// get the mean of their parts' colours, lightened; vertices in no part grey.
Eigen::MatrixXd part_vertex_colors(const Segmentation& seg, const Mesh& mesh, bool source_side);

}  // namespace xparam
