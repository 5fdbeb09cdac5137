// Terminal-node correspondence by a pruned combinatorial search and voting (Au et al. 2010,
// "Electors voting for fast automatic shape correspondence").
//
// Every source terminal is assigned a target terminal or "none". The cost of an assignment is
//   sum over matched pairs of the unary cost (descriptor differences: mean geodesic distance,
//     distance to the body centre, branch length, all / D; branch radius / median radius;
//     branch vertex share),
// + pairwise cost (for every two matched pairs, the difference of their skeleton-geodesic
//     distances / D), normalised so each pair carries about the mean of its relations,
// + orientation cost (for every three matched pairs, whether the triple product of the
//     terminals' directions from the triple's median node has the same sign on both
//     skeletons: the extrinsic cue that separates left from right),
// + the cost of every unmatched terminal on either side (higher for long, heavy branches).
// A depth-first branch-and-bound search (most important terminals first, admissible bounds)
// keeps the best `electors` complete assignments; they vote with weight exp(-dcost / T) and
// the final pairs are chosen greedily by votes. Pinned (manual) pairs take part in the
// pairwise and orientation terms and are never changed.
#pragma once

#include <utility>
#include <vector>

#include "common/json_io.h"
#include "common/skeleton_match.h"
#include "stages/skelmatch/skelmatch.h"
#include "stages/skelmatch/skeleton_tree.h"

namespace xparam::skelmatch {

struct TerminalMatching {
  std::vector<FeaturePair> pairs;  ///< automatic terminal pairs (not the pins), by source id
  json score = json::object();     ///< cost terms and search statistics
};

/// `pins`: (source node, target node) pairs fixed beforehand (any feature nodes).
TerminalMatching match_terminals(const SkelmatchOptions& options, const SkeletonTree& source,
                                 const SkeletonTree& target,
                                 const std::vector<std::pair<int, int>>& pins);

}  // namespace xparam::skelmatch
