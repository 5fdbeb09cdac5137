#include "stages/skelmatch/skelmatch.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "common/errors.h"
#include "common/log.h"
#include "stages/skelmatch/dense_map.h"
#include "stages/skelmatch/feature_voting.h"
#include "stages/skelmatch/skeleton_tree.h"

namespace xparam {
namespace {

using skelmatch::SkeletonTree;

Eigen::Vector3d point3(const json& j, const std::string& path, const std::string& what) {
  if (!j.is_array() || j.size() != 3)
    throw InvalidInputError(path, what + " must be an array of 3 numbers");
  Eigen::Vector3d p;
  for (int k = 0; k < 3; ++k) {
    const json& x = j[static_cast<size_t>(k)];
    if (!x.is_number()) throw InvalidInputError(path, what + " must be an array of 3 numbers");
    p[k] = x.get<double>();
  }
  if (!p.allFinite()) throw InvalidInputError(path, what + " is not finite");
  return p;
}

bool is_feature(const Skeleton& s, int v) {
  return std::binary_search(s.terminals.begin(), s.terminals.end(), v) ||
         std::binary_search(s.junctions.begin(), s.junctions.end(), v);
}

std::string feature_kind(const Skeleton& s, int v) {
  return std::binary_search(s.terminals.begin(), s.terminals.end(), v) ? "terminal" : "junction";
}

std::vector<int> features_of(const Skeleton& s) {
  std::vector<int> f = s.terminals;
  f.insert(f.end(), s.junctions.begin(), s.junctions.end());
  std::sort(f.begin(), f.end());
  return f;
}

/// Resolves one side of a manual pair to a feature node (ids checked, points snapped).
int resolve_side(const Skeleton& s, int id, bool has_point, const Eigen::Vector3d& point,
                 const std::string& path, const std::string& what, const std::string& side) {
  if (!has_point) {
    if (id < 0 || id >= static_cast<int>(s.nodes.size()))
      throw InvalidInputError(path, what + ": node " + std::to_string(id) + " is out of range 0.." +
                                        std::to_string(s.nodes.size() - 1) + " of the " + side +
                                        " skeleton");
    if (!is_feature(s, id))
      throw InvalidInputError(path, what + ": node " + std::to_string(id) + " of the " + side +
                                        " skeleton is not a terminal or junction");
    return id;
  }
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int v : features_of(s)) {
    double d = (s.nodes[static_cast<size_t>(v)].position - point).norm();
    if (d < best_d) {
      best_d = d;
      best = v;
    }
  }
  if (best < 0)
    throw InvalidInputError(path, what + ": the " + side +
                                      " skeleton has no terminal or junction "
                                      "to snap the point to");
  log_verbose("manual " + what + ": " + side + " point snapped to feature node " +
              std::to_string(best) + " (distance " + std::to_string(best_d) + ")");
  return best;
}

std::vector<std::pair<int, int>> resolve_manual(const ManualPairs& manual, const Skeleton& source,
                                                const Skeleton& target) {
  std::vector<std::pair<int, int>> pins;
  std::map<int, size_t> used_s, used_t;
  for (size_t i = 0; i < manual.pairs.size(); ++i) {
    const ManualPair& m = manual.pairs[i];
    const std::string what = "pairs[" + std::to_string(i) + "]";
    int s = resolve_side(source, m.source, m.has_source_point, m.source_point, manual.path, what,
                         "source");
    int t = resolve_side(target, m.target, m.has_target_point, m.target_point, manual.path, what,
                         "target");
    if (used_s.count(s))
      throw InvalidInputError(manual.path, what + " and pairs[" + std::to_string(used_s[s]) +
                                               "] both use source node " + std::to_string(s));
    if (used_t.count(t))
      throw InvalidInputError(manual.path, what + " and pairs[" + std::to_string(used_t[t]) +
                                               "] both use target node " + std::to_string(t));
    used_s[s] = i;
    used_t[t] = i;
    pins.push_back({s, t});
  }
  return pins;
}

std::vector<std::pair<int, int>> as_node_pairs(const std::vector<FeaturePair>& pairs, bool swap) {
  std::vector<std::pair<int, int>> out;
  for (const auto& p : pairs)
    out.push_back(swap ? std::make_pair(p.target, p.source) : std::make_pair(p.source, p.target));
  return out;
}

std::vector<UnmatchedFeature> unmatched_details(const SkeletonTree& tree,
                                                const std::vector<int>& unmatched,
                                                const std::vector<int>& paired,
                                                const skelmatch::DenseMap& map) {
  std::vector<UnmatchedFeature> out;
  for (int v : unmatched) {
    UnmatchedFeature u;
    u.node = v;
    u.kind = feature_kind(tree.skeleton(), v);
    u.nearest_matched_node = map.attach[static_cast<size_t>(v)];
    double best = std::numeric_limits<double>::infinity();
    for (int p : paired) {
      double d = tree.distance(v, p);
      if (d < best) {
        best = d;
        u.nearest_pair_node = p;
      }
    }
    u.maps_to = map.image[static_cast<size_t>(v)];
    out.push_back(u);
  }
  return out;
}

}  // namespace

ManualPairs manual_pairs_from_json(const json& doc, const std::string& path) {
  ManualPairs m;
  m.path = path;
  if (!doc.is_object()) throw InvalidInputError(path, "expected a JSON object with \"pairs\"");
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (it.key() != "pairs" && it.key() != "auto_complete" && it.key() != "schema" &&
        it.key() != "comment")
      throw InvalidInputError(
          path, "unknown field \"" + it.key() + "\" (expected \"pairs\", \"auto_complete\")");
  if (doc.contains("schema") && doc["schema"] != schema_tag("manual_match", 1))
    throw InvalidInputError(path,
                            "schema must be \"" + schema_tag("manual_match", 1) + "\" when given");
  const json& pairs = require_array(doc, path, "pairs");
  if (doc.contains("auto_complete")) {
    if (!doc["auto_complete"].is_boolean())
      throw InvalidInputError(path, "\"auto_complete\" must be true or false");
    m.auto_complete = doc["auto_complete"].get<bool>();
  }
  for (size_t i = 0; i < pairs.size(); ++i) {
    const json& p = pairs[i];
    const std::string what = "pairs[" + std::to_string(i) + "]";
    if (!p.is_object()) throw InvalidInputError(path, what + " must be an object");
    for (auto it = p.begin(); it != p.end(); ++it)
      if (it.key() != "source" && it.key() != "target" && it.key() != "source_point" &&
          it.key() != "target_point" && it.key() != "comment")
        throw InvalidInputError(path, what + ": unknown field \"" + it.key() +
                                          "\" (expected source or source_point, target or "
                                          "target_point)");
    ManualPair mp;
    for (const std::string side : {"source", "target"}) {
      bool has_id = p.contains(side), has_pt = p.contains(side + "_point");
      if (has_id == has_pt)
        throw InvalidInputError(
            path, what + " needs exactly one of \"" + side + "\" and \"" + side + "_point\"");
      int id = -1;
      Eigen::Vector3d pt = Eigen::Vector3d::Zero();
      if (has_id) {
        const json& j = p[side];
        if (!j.is_number_integer())
          throw InvalidInputError(path, what + "." + side + " must be an integer node id");
        id = j.get<int>();
      } else {
        pt = point3(p[side + "_point"], path, what + "." + side + "_point");
      }
      if (side == "source") {
        mp.source = id;
        mp.has_source_point = has_pt;
        mp.source_point = pt;
      } else {
        mp.target = id;
        mp.has_target_point = has_pt;
        mp.target_point = pt;
      }
    }
    m.pairs.push_back(mp);
  }
  return m;
}

void validate_skeleton_for_matching(const Skeleton& s, const std::string& path) {
  if (s.nodes.empty()) throw InvalidInputError(path, "skeleton has no nodes");
  for (const auto& n : s.nodes)
    if (!n.position.allFinite())
      throw InvalidInputError(path, "node " + std::to_string(n.id) + " has a non-finite position");
  // Connectivity.
  const size_t n = s.nodes.size();
  std::vector<std::vector<int>> adj(n);
  for (const auto& e : s.edges) {
    adj[static_cast<size_t>(e[0])].push_back(e[1]);
    adj[static_cast<size_t>(e[1])].push_back(e[0]);
  }
  std::vector<char> seen(n, 0);
  std::vector<int> stack{0};
  seen[0] = 1;
  size_t count = 1;
  while (!stack.empty()) {
    int u = stack.back();
    stack.pop_back();
    for (int v : adj[static_cast<size_t>(u)])
      if (!seen[static_cast<size_t>(v)]) {
        seen[static_cast<size_t>(v)] = 1;
        ++count;
        stack.push_back(v);
      }
  }
  if (count != n)
    throw InvalidInputError(path, "skeleton is not connected (" + std::to_string(n - count) +
                                      " of " + std::to_string(n) +
                                      " nodes unreachable from node 0)");
}

SkeletonMatch run_skelmatch(const SkelmatchOptions& options, const Skeleton& source,
                            const Skeleton& target, const ManualPairs* manual) {
  const SkeletonTree S(source, options.length_smoothing), T(target, options.length_smoothing);
  SkeletonMatch match;

  // 1. Pins.
  std::vector<std::pair<int, int>> pins;
  bool auto_complete = true;
  if (manual) {
    pins = resolve_manual(*manual, source, target);
    auto_complete = manual->auto_complete;
  }
  for (const auto& p : pins) {
    FeaturePair fp;
    fp.source = p.first;
    fp.target = p.second;
    fp.confidence = 1.0;
    fp.origin = "manual";
    fp.kind = feature_kind(source, p.first);
    match.pairs.push_back(fp);
  }

  // 2. Terminals by search and voting.
  json score = json::object();
  if (auto_complete) {
    skelmatch::TerminalMatching tm = skelmatch::match_terminals(options, S, T, pins);
    for (const auto& p : tm.pairs) match.pairs.push_back(p);
    score = tm.score;
  } else {
    score["total"] = 0.0;
    score["note"] = "manual pairs only (auto_complete false)";
  }

  // 3. Junctions from the tree structure: a branching point of the tree spanned by the paired
  // nodes maps to the median of its partners; pairs where both directions agree are matched.
  if (auto_complete) {
    std::vector<std::pair<int, int>> fwd = as_node_pairs(match.pairs, false);
    std::vector<std::pair<int, int>> bwd = as_node_pairs(match.pairs, true);
    std::map<int, double> conf_s;
    for (const auto& p : match.pairs) {
      conf_s[p.source] = p.confidence;
    }
    auto ds = skelmatch::derive_branch_images(S, T, fwd);
    auto dt = skelmatch::derive_branch_images(T, S, bwd);
    std::set<int> taken_s, taken_t;
    for (const auto& p : match.pairs) {
      taken_s.insert(p.source);
      taken_t.insert(p.target);
    }
    std::vector<FeaturePair> jpairs;
    json jdiag = json::array();
    for (const auto& [b, d] : ds) {
      auto it = dt.find(d.image);
      if (it == dt.end() || it->second.image != b) continue;
      if (taken_s.count(b) || taken_t.count(d.image)) continue;
      double anchor_conf = 0;
      for (int a : d.anchors) anchor_conf += conf_s[a];
      anchor_conf /= std::max<size_t>(1, d.anchors.size());
      FeaturePair fp;
      fp.source = b;
      fp.target = d.image;
      fp.confidence = std::clamp(std::min(d.votes, it->second.votes) * anchor_conf, 0.0, 1.0);
      fp.origin = "auto";
      fp.kind = "junction";
      jpairs.push_back(fp);
      jdiag.push_back({{"source", b},
                       {"target", d.image},
                       {"source_votes", d.votes},
                       {"target_votes", it->second.votes}});
    }
    for (const auto& p : jpairs) match.pairs.push_back(p);
    score["junction_pairs"] = jdiag;
  }
  std::stable_sort(match.pairs.begin(), match.pairs.end(),
                   [](const FeaturePair& a, const FeaturePair& b) { return a.source < b.source; });

  // 4. Dense maps both ways.
  const auto fwd = as_node_pairs(match.pairs, false);
  const auto bwd = as_node_pairs(match.pairs, true);
  skelmatch::DenseMap ms = skelmatch::build_dense_map(S, T, fwd);
  skelmatch::DenseMap mt = skelmatch::build_dense_map(T, S, bwd);
  match.source_to_target = ms.image;
  match.target_to_source = mt.image;

  // 5. Unmatched features.
  std::vector<int> paired_s, paired_t;
  for (const auto& p : match.pairs) {
    paired_s.push_back(p.source);
    paired_t.push_back(p.target);
  }
  std::sort(paired_s.begin(), paired_s.end());
  std::sort(paired_t.begin(), paired_t.end());
  for (int v : features_of(source))
    if (!std::binary_search(paired_s.begin(), paired_s.end(), v))
      match.unmatched_source.push_back(v);
  for (int v : features_of(target))
    if (!std::binary_search(paired_t.begin(), paired_t.end(), v))
      match.unmatched_target.push_back(v);
  match.unmatched_source_detail = unmatched_details(S, match.unmatched_source, paired_s, ms);
  match.unmatched_target_detail = unmatched_details(T, match.unmatched_target, paired_t, mt);

  int nterm = 0, njunc = 0, nman = 0;
  for (const auto& p : match.pairs) {
    if (p.origin == "manual")
      ++nman;
    else if (p.kind == "terminal")
      ++nterm;
    else
      ++njunc;
  }
  score["matched"] = {{"manual", nman}, {"terminal", nterm}, {"junction", njunc}};
  match.score = score;
  return match;
}

}  // namespace xparam
