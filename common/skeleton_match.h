// Skeleton-to-skeleton correspondence (schema xparam.match/1).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/skeleton.h"

namespace xparam {

/// A point on a skeleton, continuously: branch + arc-length parameter (see SkeletonCoordinate).
using SkeletonPoint = SkeletonCoordinate;

struct FeaturePair {
  int source = -1;        ///< source feature node id (terminal or junction)
  int target = -1;        ///< target feature node id
  double confidence = 0;  ///< in [0, 1]
  std::string origin;     ///< "auto" or "manual"
  std::string kind;       ///< "terminal" or "junction" (of the source node)
};

/// A feature node without a partner and where it lands (thesis §3.2: the image of the nearest
/// node that has a correspondence).
struct UnmatchedFeature {
  int node = -1;     ///< feature node id on its own skeleton
  std::string kind;  ///< "terminal" or "junction"
  /// The nearest node lying on a matched path (its image is this feature's image); the node
  /// itself when the feature lies on a matched path (e.g. an unpaired junction).
  int nearest_matched_node = -1;
  int nearest_pair_node = -1;  ///< the nearest paired feature node on the same skeleton
  SkeletonPoint maps_to;       ///< its image on the other skeleton
};

struct SkeletonMatch {
  std::vector<FeaturePair> pairs;
  std::vector<int> unmatched_source;  ///< source feature nodes without a partner
  std::vector<int> unmatched_target;  ///< target feature nodes without a partner
  std::vector<UnmatchedFeature> unmatched_source_detail;  ///< one per unmatched_source entry
  std::vector<UnmatchedFeature> unmatched_target_detail;  ///< one per unmatched_target entry
  /// Per source node (indexed by node id): where it lands on the target skeleton.
  std::vector<SkeletonPoint> source_to_target;
  /// Per target node: where it lands on the source skeleton.
  std::vector<SkeletonPoint> target_to_source;
  json score = json::object();  ///< total cost and its terms, for inspection
};

/// Maps a continuous source skeleton coordinate to a point on the target skeleton by
/// interpolating source_to_target between the two nodes of `branch` that bracket `t`.
Eigen::Vector3d map_source_coordinate(const SkeletonMatch& match, const Skeleton& source,
                                      const SkeletonCoordinate& c);
/// The same for the reverse direction.
Eigen::Vector3d map_target_coordinate(const SkeletonMatch& match, const Skeleton& target,
                                      const SkeletonCoordinate& c);

json skeleton_match_to_json(const SkeletonMatch& match);
/// Parses and validates (node ids in range of the two skeletons). Throws
/// InvalidInputError(path,..).
SkeletonMatch skeleton_match_from_json(const json& doc, const std::string& path,
                                       const Skeleton& source, const Skeleton& target);

constexpr int kMatchSchemaMajor = 1;

}  // namespace xparam
