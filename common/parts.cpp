#include "common/parts.h"

#include <algorithm>
#include <utility>

#include "common/errors.h"

namespace xparam {
namespace {

json side_to_json(const PartSide& s) {
  json loops = json::array();
  for (const auto& b : s.boundaries)
    loops.push_back({{"vertices", b.vertices},
                     {"cut", b.cut},
                     {"open", b.open},
                     {"fill", b.open ? "none" : "fan"}});
  return {{"nodes", s.nodes},
          {"core_faces", s.core_faces},
          {"faces", s.faces},
          {"boundaries", std::move(loops)}};
}

void check_ids(const std::vector<int>& ids, int n, const std::string& path,
               const std::string& what) {
  for (int x : ids)
    if (x < 0 || x >= n)
      throw InvalidInputError(path, what + " has id " + std::to_string(x) + " out of range 0.." +
                                        std::to_string(n - 1));
}

PartSide side_from_json(const json& j, const std::string& path, const std::string& where, int nv,
                        int nf) {
  PartSide s;
  s.nodes = json_ints(require_array(j, path, "nodes"));
  s.core_faces = json_ints(require_array(j, path, "core_faces"));
  s.faces = json_ints(require_array(j, path, "faces"));
  check_ids(s.core_faces, nf, path, where + ".core_faces");
  check_ids(s.faces, nf, path, where + ".faces");
  if (s.faces.empty()) throw InvalidInputError(path, where + " has no faces");
  if (!std::is_sorted(s.faces.begin(), s.faces.end()) ||
      std::adjacent_find(s.faces.begin(), s.faces.end()) != s.faces.end())
    throw InvalidInputError(path, where + ".faces must be sorted and unique");
  int open = 0;
  for (const auto& b : require_array(j, path, "boundaries")) {
    PartBoundary pb;
    pb.vertices = json_ints(require_array(b, path, "vertices"));
    check_ids(pb.vertices, nv, path, where + ".boundaries.vertices");
    if (pb.vertices.size() < 3)
      throw InvalidInputError(path, where + " has a boundary loop with fewer than 3 vertices");
    pb.cut = json_int_value(b, "cut", -1);
    pb.open = b.value("open", false);
    open += pb.open ? 1 : 0;
    s.boundaries.push_back(std::move(pb));
  }
  if (open != 1)
    throw InvalidInputError(
        path, where + " must have exactly one open boundary loop, has " + std::to_string(open));
  return s;
}

}  // namespace

json segmentation_to_json(const Segmentation& seg) {
  json parts = json::array();
  for (const auto& p : seg.parts) {
    json mps = json::array();
    for (const auto& m : p.matching_points)
      mps.push_back({{"source_vertex", m.source_vertex},
                     {"target_vertex", m.target_vertex},
                     {"origin", m.origin},
                     {"cut", m.cut}});
    // Public interface: source_faces / target_faces (core and overlap together).
    parts.push_back({{"id", p.id},
                     {"source_faces", p.source.faces},
                     {"target_faces", p.target.faces},
                     {"source", side_to_json(p.source)},
                     {"target", side_to_json(p.target)},
                     {"open_cut", p.open_cut},
                     {"matching_points", std::move(mps)}});
  }
  json cuts = json::array();
  for (const auto& c : seg.cuts)
    cuts.push_back({{"id", c.id},
                    {"source_node", c.source_node},
                    {"target_node", c.target_node},
                    {"parts", {c.parts[0], c.parts[1]}},
                    {"source", {{"branch", c.source_branch}, {"t", c.source_t}}},
                    {"target", {{"branch", c.target_branch}, {"t", c.target_t}}}});
  return {{"schema", schema_tag("parts", kPartsSchemaMajor)},
          {"source_mesh", {{"vertices", seg.source_vertices}, {"faces", seg.source_faces}}},
          {"target_mesh", {{"vertices", seg.target_vertices}, {"faces", seg.target_faces}}},
          {"cuts", std::move(cuts)},
          {"parts", std::move(parts)}};
}

Segmentation segmentation_from_json(const json& doc, const std::string& path) {
  Segmentation seg;
  const json& sm = require_field(doc, path, "source_mesh");
  const json& tm = require_field(doc, path, "target_mesh");
  seg.source_vertices = json_int_value(sm, "vertices", 0);
  seg.source_faces = json_int_value(sm, "faces", 0);
  seg.target_vertices = json_int_value(tm, "vertices", 0);
  seg.target_faces = json_int_value(tm, "faces", 0);
  const json& parts = require_array(doc, path, "parts");
  if (parts.empty()) throw InvalidInputError(path, "has no parts");
  for (size_t i = 0; i < parts.size(); ++i) {
    const json& pj = parts[i];
    Part p;
    p.id = json_int_value(pj, "id", -1);
    if (p.id != static_cast<int>(i))
      throw InvalidInputError(path, "parts[" + std::to_string(i) + "] has id " +
                                        std::to_string(p.id) + " (ids must be 0..n-1 in order)");
    const std::string where = "parts[" + std::to_string(i) + "]";
    p.open_cut = json_int_value(pj, "open_cut", -1);
    p.source = side_from_json(require_field(pj, path, "source"), path, where + ".source",
                              seg.source_vertices, seg.source_faces);
    p.target = side_from_json(require_field(pj, path, "target"), path, where + ".target",
                              seg.target_vertices, seg.target_faces);
    for (const auto& m : require_array(pj, path, "matching_points")) {
      MatchingPoint mp;
      mp.source_vertex = json_int_value(m, "source_vertex", -1);
      mp.target_vertex = json_int_value(m, "target_vertex", -1);
      mp.origin = m.value("origin", "auto");
      mp.cut = json_int_value(m, "cut", -1);
      if (mp.source_vertex < 0 || mp.source_vertex >= seg.source_vertices || mp.target_vertex < 0 ||
          mp.target_vertex >= seg.target_vertices)
        throw InvalidInputError(path, where + " has a matching point out of range");
      p.matching_points.push_back(mp);
    }
    seg.parts.push_back(std::move(p));
  }
  for (const auto& cj : require_array(doc, path, "cuts")) {
    SkeletonCut c;
    c.id = json_int_value(cj, "id", -1);
    c.source_node = json_int_value(cj, "source_node", -1);
    c.target_node = json_int_value(cj, "target_node", -1);
    if (cj.contains("source") && cj["source"].is_object()) {
      c.source_branch = json_int_value(cj["source"], "branch", -1);
      c.source_t = cj["source"].value("t", 0.0);
    }
    if (cj.contains("target") && cj["target"].is_object()) {
      c.target_branch = json_int_value(cj["target"], "branch", -1);
      c.target_t = cj["target"].value("t", 0.0);
    }
    const json& pr = require_array(cj, path, "parts");
    if (pr.size() != 2) throw InvalidInputError(path, "cut parts must be a pair");
    c.parts = {json_int(pr[0]), json_int(pr[1])};
    for (int x : c.parts)
      if (x < 0 || x >= static_cast<int>(seg.parts.size()))
        throw InvalidInputError(path, "cut " + std::to_string(c.id) + " names a part out of range");
    seg.cuts.push_back(c);
  }
  return seg;
}

}  // namespace xparam
