#include "common/skeleton_match.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "common/errors.h"

namespace xparam {
namespace {

json vec_json(const Eigen::Vector3d& p) { return json::array({p.x(), p.y(), p.z()}); }

json point_json(const SkeletonPoint& p) {
  return {{"branch", p.branch}, {"t", p.t}, {"point", vec_json(p.point)}};
}

json dense_json(const std::vector<SkeletonPoint>& pts) {
  json b = json::array(), t = json::array(), p = json::array();
  for (const auto& x : pts) {
    b.push_back(x.branch);
    t.push_back(x.t);
    p.push_back(vec_json(x.point));
  }
  return {{"branch", b}, {"t", t}, {"point", p}};
}

json unmatched_json(const std::vector<UnmatchedFeature>& v) {
  json a = json::array();
  for (const auto& u : v)
    a.push_back({{"node", u.node},
                 {"kind", u.kind},
                 {"nearest_matched_node", u.nearest_matched_node},
                 {"nearest_pair_node", u.nearest_pair_node},
                 {"maps_to", point_json(u.maps_to)}});
  return a;
}

int get_int(const json& j, const std::string& path, const std::string& what) {
  if (!j.is_number_integer()) throw InvalidInputError(path, what + " must be an integer");
  return json_int(j);
}

double get_number(const json& j, const std::string& path, const std::string& what) {
  if (!j.is_number()) throw InvalidInputError(path, what + " must be a number");
  double x = j.get<double>();
  if (!std::isfinite(x)) throw InvalidInputError(path, what + " is not finite");
  return x;
}

Eigen::Vector3d get_vec3(const json& j, const std::string& path, const std::string& what) {
  if (!j.is_array() || j.size() != 3)
    throw InvalidInputError(path, what + " must be an array of 3 numbers");
  Eigen::Vector3d p;
  for (int k = 0; k < 3; ++k)
    p[k] = get_number(j[static_cast<size_t>(k)], path, what + "[" + std::to_string(k) + "]");
  return p;
}

bool is_feature(const Skeleton& s, int v) {
  return std::binary_search(s.terminals.begin(), s.terminals.end(), v) ||
         std::binary_search(s.junctions.begin(), s.junctions.end(), v);
}

int node_id(const json& j, const std::string& path, const std::string& what, const Skeleton& s,
            const std::string& side, bool feature) {
  int v = get_int(j, path, what);
  if (v < 0 || v >= static_cast<int>(s.nodes.size()))
    throw InvalidInputError(path, what + " = " + std::to_string(v) + " is out of range 0.." +
                                      std::to_string(static_cast<int>(s.nodes.size()) - 1) +
                                      " of the " + side + " skeleton");
  if (feature && !is_feature(s, v))
    throw InvalidInputError(path, what + " = " + std::to_string(v) +
                                      " is not a terminal or "
                                      "junction of the " +
                                      side + " skeleton");
  return v;
}

SkeletonPoint point_from_json(const json& j, const std::string& path, const std::string& what,
                              const Skeleton& on) {
  if (!j.is_object()) throw InvalidInputError(path, what + " must be an object");
  SkeletonPoint p;
  p.branch = get_int(require_field(j, path, "branch"), path, what + ".branch");
  p.t = get_number(require_field(j, path, "t"), path, what + ".t");
  p.point = get_vec3(require_field(j, path, "point"), path, what + ".point");
  if (p.branch < 0 || p.branch >= static_cast<int>(on.branches.size()))
    throw InvalidInputError(path, what + ".branch out of range");
  return p;
}

std::vector<SkeletonPoint> dense_from_json(const json& doc, const std::string& path,
                                           const std::string& field, const Skeleton& from,
                                           const Skeleton& on) {
  const json& d = require_field(doc, path, field);
  if (!d.is_object()) throw InvalidInputError(path, "field \"" + field + "\" must be an object");
  const json& b = require_array(d, path, "branch");
  const json& t = require_array(d, path, "t");
  const json& p = require_array(d, path, "point");
  const size_t n = from.nodes.size();
  if (b.size() != n || t.size() != n || p.size() != n)
    throw InvalidInputError(path, field + " must have one entry per node (" + std::to_string(n) +
                                      "), has " + std::to_string(b.size()));
  std::vector<SkeletonPoint> out(n);
  const int nb = static_cast<int>(on.branches.size());
  for (size_t i = 0; i < n; ++i) {
    const std::string what = field + "[" + std::to_string(i) + "]";
    SkeletonPoint& x = out[i];
    x.branch = get_int(b[i], path, what + ".branch");
    if (x.branch < 0 || x.branch >= nb)
      throw InvalidInputError(path, what + ".branch = " + std::to_string(x.branch) +
                                        " is out of range 0.." + std::to_string(nb - 1));
    x.t = get_number(t[i], path, what + ".t");
    double len = on.branches[static_cast<size_t>(x.branch)].length;
    double tol = 1e-6 * std::max(1.0, len);
    if (x.t < -tol || x.t > len + tol)
      throw InvalidInputError(path, what + ".t = " + std::to_string(x.t) +
                                        " is outside its branch [0, " + std::to_string(len) + "]");
    x.point = get_vec3(p[i], path, what + ".point");
  }
  return out;
}

std::vector<int> id_list(const json& doc, const std::string& path, const std::string& field,
                         const Skeleton& s, const std::string& side) {
  std::vector<int> out;
  const json& a = require_array(doc, path, field);
  for (size_t i = 0; i < a.size(); ++i)
    out.push_back(node_id(a[i], path, field + "[" + std::to_string(i) + "]", s, side, true));
  return out;
}

std::vector<UnmatchedFeature> unmatched_from_json(const json& doc, const std::string& path,
                                                  const std::string& field, const Skeleton& own,
                                                  const Skeleton& other, const std::string& side) {
  std::vector<UnmatchedFeature> out;
  if (!doc.contains(field)) return out;
  const json& a = require_array(doc, path, field);
  for (size_t i = 0; i < a.size(); ++i) {
    const std::string what = field + "[" + std::to_string(i) + "]";
    const json& j = a[i];
    if (!j.is_object()) throw InvalidInputError(path, what + " must be an object");
    UnmatchedFeature u;
    u.node = node_id(require_field(j, path, "node"), path, what + ".node", own, side, true);
    u.kind = j.value("kind", "");
    u.nearest_matched_node = json_int_value(j, "nearest_matched_node", -1);
    u.nearest_pair_node = json_int_value(j, "nearest_pair_node", -1);
    if (u.nearest_matched_node >= static_cast<int>(own.nodes.size()) ||
        u.nearest_pair_node >= static_cast<int>(own.nodes.size()))
      throw InvalidInputError(path, what + ": node id out of range");
    u.maps_to = point_from_json(require_field(j, path, "maps_to"), path, what + ".maps_to", other);
    out.push_back(u);
  }
  return out;
}

Eigen::Vector3d map_coordinate(const std::vector<SkeletonPoint>& image, const Skeleton& from,
                               const SkeletonCoordinate& c, const char* fn) {
  if (image.size() != from.nodes.size())
    throw AlgorithmError(std::string(fn) + ": the match has " + std::to_string(image.size()) +
                         " node images but the skeleton has " + std::to_string(from.nodes.size()) +
                         " nodes");
  if (c.branch < 0 || c.branch >= static_cast<int>(from.branches.size()))
    throw AlgorithmError(std::string(fn) + ": branch " + std::to_string(c.branch) +
                         " out of range");
  const SkeletonBranch& b = from.branches[static_cast<size_t>(c.branch)];
  if (b.nodes.size() == 1) return image[static_cast<size_t>(b.nodes[0])].point;
  const double t = std::clamp(c.t, 0.0, b.length);
  auto it = std::upper_bound(b.arc.begin(), b.arc.end(), t);
  size_t i = static_cast<size_t>(
      std::clamp<long>(it - b.arc.begin(), 1, static_cast<long>(b.arc.size()) - 1));
  double seg = b.arc[i] - b.arc[i - 1];
  double u = seg > 0 ? (t - b.arc[i - 1]) / seg : 0.0;
  return (1 - u) * image[static_cast<size_t>(b.nodes[i - 1])].point +
         u * image[static_cast<size_t>(b.nodes[i])].point;
}

}  // namespace

Eigen::Vector3d map_source_coordinate(const SkeletonMatch& match, const Skeleton& source,
                                      const SkeletonCoordinate& c) {
  return map_coordinate(match.source_to_target, source, c, "map_source_coordinate");
}

Eigen::Vector3d map_target_coordinate(const SkeletonMatch& match, const Skeleton& target,
                                      const SkeletonCoordinate& c) {
  return map_coordinate(match.target_to_source, target, c, "map_target_coordinate");
}

json skeleton_match_to_json(const SkeletonMatch& m) {
  json pairs = json::array();
  for (const auto& p : m.pairs)
    pairs.push_back({{"source", p.source},
                     {"target", p.target},
                     {"confidence", p.confidence},
                     {"origin", p.origin},
                     {"kind", p.kind}});
  return {{"schema", schema_tag("match", kMatchSchemaMajor)},
          {"source", {{"nodes", m.source_to_target.size()}}},
          {"target", {{"nodes", m.target_to_source.size()}}},
          {"pairs", std::move(pairs)},
          {"unmatched_source", m.unmatched_source},
          {"unmatched_target", m.unmatched_target},
          {"unmatched_source_detail", unmatched_json(m.unmatched_source_detail)},
          {"unmatched_target_detail", unmatched_json(m.unmatched_target_detail)},
          {"source_to_target", dense_json(m.source_to_target)},
          {"target_to_source", dense_json(m.target_to_source)},
          {"score", m.score}};
}

SkeletonMatch skeleton_match_from_json(const json& doc, const std::string& path,
                                       const Skeleton& source, const Skeleton& target) {
  SkeletonMatch m;
  if (!doc.is_object()) throw InvalidInputError(path, "expected a JSON object");
  for (const char* side : {"source", "target"}) {
    const Skeleton& s = std::string(side) == "source" ? source : target;
    if (doc.contains(side) && doc[side].is_object() && doc[side].contains("nodes")) {
      int n = doc[side]["nodes"].is_number_integer() ? json_int(doc[side]["nodes"]) : -1;
      if (n != static_cast<int>(s.nodes.size()))
        throw InvalidInputError(path, std::string("was made for a ") + side + " skeleton with " +
                                          std::to_string(n) + " nodes, this one has " +
                                          std::to_string(s.nodes.size()));
    }
  }
  const json& pairs = require_array(doc, path, "pairs");
  std::set<int> used_s, used_t;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const std::string what = "pairs[" + std::to_string(i) + "]";
    const json& j = pairs[i];
    if (!j.is_object()) throw InvalidInputError(path, what + " must be an object");
    FeaturePair p;
    p.source =
        node_id(require_field(j, path, "source"), path, what + ".source", source, "source", true);
    p.target =
        node_id(require_field(j, path, "target"), path, what + ".target", target, "target", true);
    p.confidence = get_number(require_field(j, path, "confidence"), path, what + ".confidence");
    if (p.confidence < 0 || p.confidence > 1)
      throw InvalidInputError(path, what + ".confidence must be in [0, 1]");
    p.origin = j.value("origin", "auto");
    if (p.origin != "auto" && p.origin != "manual")
      throw InvalidInputError(path, what + ".origin must be \"auto\" or \"manual\"");
    p.kind = j.value("kind", "");
    if (!used_s.insert(p.source).second)
      throw InvalidInputError(
          path, what + ": source node " + std::to_string(p.source) + " is paired twice");
    if (!used_t.insert(p.target).second)
      throw InvalidInputError(
          path, what + ": target node " + std::to_string(p.target) + " is paired twice");
    m.pairs.push_back(p);
  }
  m.unmatched_source = id_list(doc, path, "unmatched_source", source, "source");
  m.unmatched_target = id_list(doc, path, "unmatched_target", target, "target");
  for (int v : m.unmatched_source)
    if (used_s.count(v))
      throw InvalidInputError(path,
                              "source node " + std::to_string(v) + " is both paired and unmatched");
  for (int v : m.unmatched_target)
    if (used_t.count(v))
      throw InvalidInputError(path,
                              "target node " + std::to_string(v) + " is both paired and unmatched");
  m.unmatched_source_detail =
      unmatched_from_json(doc, path, "unmatched_source_detail", source, target, "source");
  m.unmatched_target_detail =
      unmatched_from_json(doc, path, "unmatched_target_detail", target, source, "target");
  m.source_to_target = dense_from_json(doc, path, "source_to_target", source, target);
  m.target_to_source = dense_from_json(doc, path, "target_to_source", target, source);
  if (doc.contains("score")) m.score = doc["score"];
  return m;
}

}  // namespace xparam
