// Stage 2 of the pipeline (thesis §3.2, second half): automatic skeleton-to-skeleton
// correspondence. Terminal nodes are matched by a pruned combinatorial search scored by
// intrinsic consistency (skeleton geodesics / D, limb and branch lengths / D, radii / median
// radius, vertex shares) plus an extrinsic orientation cue (signs of triple products) that
// separates left from right; the best candidates vote (Au et al. 2010, "Electors voting", see
// feature_voting.h). Junctions follow from the tree structure: a branching point of the tree
// spanned by the paired nodes maps to the median of its partners, and is paired when both
// directions agree. Every node is then mapped onto the other skeleton by arc-length
// interpolation along matched paths; nodes of unmatched branches take the image of the nearest
// node that has a correspondence (their attachment point).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"

namespace xparam {

struct SkelmatchOptions {
  /// Tolerance of the skeleton-geodesic distance between two matched terminals (units of D).
  double sigma_geodesic = 0.08;
  /// ... plus this fraction of the longer of the two distances (proportions differ between
  /// species: a camel's legs are twice as long as a cow's, in units of D).
  double sigma_geodesic_relative = 0.2;
  /// Tolerance of the vertex-weighted mean geodesic distance of a terminal (units of D).
  double sigma_eccentricity = 0.12;
  /// Tolerance of limb and terminal branch lengths (units of D).
  double sigma_length = 0.15;
  /// A terminal's limb runs from it towards the body centre through junctions whose side
  /// subtrees are all spurs (toes, fingers, ears) and ends at the first junction with a side
  /// subtree that is not. A spur is short (extent below max(spur_extent * D, spur_ratio *
  /// distance walked)) and light (vertex weight below max(spur_share * total, spur_ratio *
  /// weight of the part walked)): a head next to an arm is no spur, however short.
  double spur_extent = 0.1;
  double spur_share = 0.1;
  double spur_ratio = 0.5;
  /// Tolerance of log(mean limb radius / median radius).
  double sigma_radius = 0.6;
  /// Tolerance of the vertex share of a limb or terminal branch: base + relative * share.
  double sigma_share_base = 0.02;
  double sigma_share_relative = 0.35;
  /// Symmetric pairs should map to symmetric pairs (arms to arms, not to an arm and the head).
  /// Two terminals of one skeleton score exp(-residual / temperature), the residual being the
  /// mean of: the squared relative differences (/ tolerance) of their sorted tree distances to
  /// the other terminals, their extents' mean squared residual, and the squared difference
  /// (/ angle, radians) of their angles with the direction from where they meet to the body
  /// centre. Mutually best scoring pairs (limb groups acting as one) are symmetric pairs, with a
  /// strength ramping from 0 at `low` to 1 at `high`. A relation between two matched pairs that
  /// contradicts this structure (a symmetric pair on one side whose partners on the other side
  /// have other partners) costs up to `weight` (in units of a capped relation residual); 0
  /// disables the term.
  double symmetry_weight = 20.0;
  double symmetry_temperature = 0.5;
  double symmetry_tolerance = 0.2;
  double symmetry_angle = 0.6;
  double symmetry_low = 0.7;
  double symmetry_high = 0.9;
  /// Weight of the extrinsic left/right (triple product sign) term; 0 disables it.
  double orientation_weight = 2.0;
  /// |normalised triple product| at which a flipped triple costs fully (smaller: linearly less).
  double orientation_conditioning = 0.15;
  /// Cost of leaving a terminal unmatched: base + length * (branch length / D) + share *
  /// (vertex share of its branch). Long, heavy limbs are expensive to drop, short spurs cheap.
  double unmatched_base = 0.6;
  double unmatched_length = 10.0;
  double unmatched_share = 20.0;
  /// Search: target candidates kept per source terminal (best unary cost first).
  int candidates_per_terminal = 16;
  /// Search: at most this many terminals per skeleton take part (most important first); the
  /// rest are reported unmatched.
  int max_terminals = 40;
  /// Search: number of best complete candidates (electors) kept for voting.
  int electors = 48;
  /// Search: electors may cost at most this much more than the best one.
  double elector_window = 2.0;
  /// Voting: elector weight exp(-(cost - best) / temperature).
  double vote_temperature = 0.5;
  /// Search: expansion budget (the best electors found so far are used when it runs out).
  int search_budget = 2000000;
  /// Lengths are measured on branch polylines smoothed this many times (robust to zig-zags).
  int length_smoothing = 10;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SkelmatchOptions, sigma_geodesic, sigma_geodesic_relative,
                                   sigma_eccentricity, sigma_length, spur_extent, spur_share,
                                   spur_ratio, sigma_radius, sigma_share_base, sigma_share_relative,
                                   symmetry_weight, symmetry_temperature, symmetry_tolerance,
                                   symmetry_angle, symmetry_low, symmetry_high, orientation_weight,
                                   orientation_conditioning, unmatched_base, unmatched_length,
                                   unmatched_share, candidates_per_terminal, max_terminals,
                                   electors, elector_window, vote_temperature, search_budget,
                                   length_smoothing)

/// One hand-given correspondence. Each side is a node id (>= 0) or a 3D point that is snapped
/// to the nearest feature node (terminal or junction) of that skeleton.
struct ManualPair {
  int source = -1;
  int target = -1;
  bool has_source_point = false;
  bool has_target_point = false;
  Eigen::Vector3d source_point = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_point = Eigen::Vector3d::Zero();
};

/// The manual override file:
///   {"pairs": [{"source": 12, "target": 40},
///              {"source_point": [x, y, z], "target_point": [x, y, z]},
///              {"source": 7, "target_point": [x, y, z]}],
///    "auto_complete": true}
/// Pinned pairs are kept as given (origin "manual"); with auto_complete (default true) the
/// search matches the remaining features consistently with the pins, otherwise only the pins
/// are matched.
struct ManualPairs {
  std::vector<ManualPair> pairs;
  bool auto_complete = true;
  std::string path;  ///< file the pairs came from, for messages
};

/// Parses and validates the manual override document read from `path` (shape only; ids are
/// checked against the skeletons by run_skelmatch). Throws InvalidInputError(path, ...).
ManualPairs manual_pairs_from_json(const json& doc, const std::string& path);

/// Checks that a skeleton can be matched (connected, at least one node, finite positions).
/// Throws InvalidInputError(path, ...).
void validate_skeleton_for_matching(const Skeleton& skeleton, const std::string& path);

/// Computes the correspondence between `source` and `target`. `manual` may be null. Throws
/// InvalidInputError(manual->path, ...) for manual pairs that name no feature node or repeat
/// a node, AlgorithmError on internal failure.
SkeletonMatch run_skelmatch(const SkelmatchOptions& options, const Skeleton& source,
                            const Skeleton& target, const ManualPairs* manual);

}  // namespace xparam
