// Terminal-node correspondence by a pruned combinatorial search and voting (Au et al. 2010,
// "Electors voting for fast automatic shape correspondence").
//
// Descriptors (scale-free, lengths measured on smoothed branch polylines, units of D): the
// vertex-weighted mean geodesic distance of the terminal, its distance to the body centre, and
// length, vertex share and radius (/ median radius) of its own terminal branch and of its limb
// (walked towards the centre through junctions whose side subtrees are spurs, short and light:
// toes, fingers, ears; a head is never a spur of an arm). Terminals of one limb that lie close
// together form a limb group (the toes of a foot, the fingers of a hand).
//
// Every source terminal is assigned a target terminal or "none". The cost of an assignment is
//   unary:       per pair, the mean squared (capped) descriptor residual, taking the best of
//                the own-branch / limb combinations on either side,
// + pairwise:    per pair, the mean over its relations to the other pairs of the squared
//                difference of skeleton-geodesic distances / D (tolerance growing with the
//                distance: proportions differ between species), plus a fixed cost for a
//                relation contradicting the symmetric pairs: two terminals of one skeleton
//                that are each other's best look-alikes (two arms, two front legs, two horns:
//                same sorted distances to the other terminals, same extents, same angle with
//                the body axis) should map to such a pair, not to an arm and the head or a leg
//                and the tail,
// + orientation: per pair, the mean over its triples of a flip cost: the triple product of
//                the three terminals' directions from the triple's median node must have the
//                same sign on both skeletons (the extrinsic cue that separates left from right;
//                a mirror image flips every triple),
// + unmatched:   every unmatched terminal (more for long, heavy branches), plus, for a limb
//                none of whose terminals is matched, the limb's worth beyond that.
// The search is a depth-first branch and bound (most important terminals first, admissible
// bounds: relation terms at their smallest possible weight, free targets' unmatched costs);
// terminals of one limb group map into one limb group, and of near-identical "twins" (two toes
// of a foot) only the first may be matched alone. It keeps the best `electors` complete
// assignments within `elector_window` of the best; they vote with weight
// exp(-(cost - best) / T) for limb-group pairs, and the final pairs are chosen greedily by
// votes (inside a group pair by individual votes). Pinned (manual) pairs take part in the
// pairwise and orientation terms and are never changed.
#pragma once

#include <utility>
#include <vector>

#include "common/json_io.h"
#include "common/skeleton_match.h"
#include "stages/skelmatch/skeleton_tree.h"
#include "stages/skelmatch/skelmatch.h"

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
