// From feature pairs to a dense node-to-skeleton map (thesis §3.2): junctions follow from the
// tree structure (the median of three paired nodes maps to the median of their partners), nodes
// between two paired features are interpolated by arc-length fraction along the partner path,
// and nodes off the matched paths take the image of the nearest node on them.
#pragma once

#include <map>
#include <utility>
#include <vector>

#include "common/skeleton_match.h"
#include "stages/skelmatch/skeleton_tree.h"

namespace xparam::skelmatch {

/// The image of a branching point of the Steiner tree spanned by the paired nodes.
struct DerivedImage {
  int image = -1;            ///< node on the other skeleton
  double votes = 0;          ///< share of the direction triples that agree on `image`
  std::vector<int> anchors;  ///< the nearest paired node in each Steiner direction
};

/// Branching points (Steiner degree >= 3) of the tree spanned by the `from` nodes of `pairs`
/// (from node, to node) that are not paired themselves, each with its image: the most voted
/// median, on `to`, of the partners of the nearest paired nodes in three of its directions.
std::map<int, DerivedImage> derive_branch_images(const SkeletonTree& from, const SkeletonTree& to,
                                                 const std::vector<std::pair<int, int>>& pairs);

struct DenseMap {
  std::vector<SkeletonPoint> image;  ///< per `from` node: its point on `to`
  /// Per node: the nearest node on the matched paths (itself when on them), -1 without pairs.
  std::vector<int> attach;
};

/// Maps every node of `from` onto `to` given the paired nodes.
DenseMap build_dense_map(const SkeletonTree& from, const SkeletonTree& to,
                         const std::vector<std::pair<int, int>>& pairs);

}  // namespace xparam::skelmatch
