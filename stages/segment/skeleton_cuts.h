// Skeleton side of the segmentation (thesis §3.3.1): filter small terminal paths, find the main
// paths of what remains, place a cut on each, transfer cuts to the other skeleton through the
// skeleton-to-skeleton map, and split a skeleton at its cut points into pieces.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <functional>
#include <vector>

#include "common/skeleton.h"
#include "common/skeleton_match.h"

namespace xparam {

/// A chain of original skeleton branches between two feature nodes of the filtered skeleton
/// (nodes whose degree in the filtered skeleton is not 2).
struct SkeletonPath {
  std::vector<int> branches;   ///< original branch ids, from `start` to `end`
  std::vector<char> reversed;  ///< 1: the branch runs from the path's end toward its start
  std::vector<double> offset;  ///< path arc length where each branch begins
  int start = -1, end = -1;    ///< feature nodes (equal for a loop)
  double length = 0;
  bool terminal = false;  ///< one end has degree 1 in the filtered skeleton
};

struct FilteredSkeleton {
  std::vector<char> branch_kept;  ///< per original branch
  std::vector<int> degree;        ///< per node: branch ends at it among kept branches
  std::vector<SkeletonPath> paths;
  std::vector<int> removed_tips;  ///< degree-1 nodes whose terminal paths were filtered, in order
  bool kept(int node) const { return degree[static_cast<size_t>(node)] > 0; }
};

/// Filters terminal paths (a degree-1 node of the current filtered skeleton and the chain of
/// branches up to the first node of degree >= 3), one at a time, shortest first, while the
/// skeleton keeps more than two terminals or has a cycle. A path is filtered when
///   length < min_length * D, or
///   vertex share (its branches' vertices plus those of paths filtered into it) < min_share, or
///   force_remove(tip) is true.
/// Filtered vertices stay with the path they hang from (they simply belong to whatever piece
/// their branch lies in once the kept paths are cut).
FilteredSkeleton filter_skeleton(const Skeleton& s, double min_length, double min_share,
                                 const std::function<bool(int)>& force_remove);

/// A cut point on a skeleton.
struct CutPoint {
  int branch = -1;
  double t = 0;  ///< arc length along the branch
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d tangent = Eigen::Vector3d::UnitX();  ///< unit branch direction at t
  int node = -1;                                       ///< nearest node of the branch
};

/// The point at path arc length `s` of `path` (clamped).
CutPoint cut_on_path(const Skeleton& s, const SkeletonPath& path, double arc);
/// The point at (branch, t) with its tangent and nearest node.
CutPoint cut_at(const Skeleton& s, int branch, double t);

/// A cut at path arc length `arc` (measured from path.start; the inner end is path.start if
/// inner_at_start), moved off the nodes inside the path where filtered branches hang (nodes of
/// `degree` >= 3 on the original skeleton, which have degree 2 on the filtered one): a cut
/// within `clearance` node radii of such a node would split a hub (a head with its ears and
/// jaw, a paw with its toes) between two parts, and whichever side of the cut the node falls on
/// takes the hub's filtered branches with it, which need not agree between the two meshes. The
/// cut moves toward the inner end, past the node's window (so the hub stays with the outer
/// part); if that leaves the middle 80 % of the path or comes within `clearance` radii of one of
/// its ends, it moves outward instead; if both fail, or clearance <= 0, `arc` is returned.
double move_cut_off_hubs(const Skeleton& s, const SkeletonPath& path,
                         const std::vector<int>& degree, double arc, bool inner_at_start,
                         double clearance);

/// Transfers a source cut to the target: the two source nodes bracketing the cut are mapped by
/// match.source_to_target; if both images lie on the same target branch the image parameter is
/// interpolated, otherwise the nearer node's image is taken.
CutPoint transfer_cut(const Skeleton& source, const Skeleton& target, const SkeletonMatch& match,
                      const CutPoint& cut);

/// A skeleton split at cut points into connected pieces.
struct SkeletonPieces {
  int count = 0;
  /// Per branch: its cuts as (t, cut index), ascending.
  std::vector<std::vector<std::pair<double, int>>> branch_cuts;
  std::vector<int> segment_base;   ///< per branch: index of its first segment
  std::vector<int> segment_piece;  ///< per segment: its piece
  std::vector<int> node_piece;     ///< per node
  /// Per cut: the piece on its low-t side and on its high-t side.
  std::vector<std::array<int, 2>> cut_sides;
  /// The piece of point (branch, t): t beyond a cut (strictly) lies on its high side.
  int piece(int branch, double t) const;
};

/// Pieces are numbered by their smallest node id (pieces without a node last, by segment).
SkeletonPieces split_skeleton(const Skeleton& s, const std::vector<CutPoint>& cuts);

/// Skeleton graph distance from a point on a branch to every node (Dijkstra over edges).
std::vector<double> distances_from_point(const Skeleton& s, int branch, double t);

}  // namespace xparam
