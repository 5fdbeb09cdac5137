#include "common/embedding_io.h"

#include <cmath>
#include <utility>

#include "common/errors.h"

namespace xparam {

json rows_to_json(const Eigen::MatrixXd& M) {
  json a = json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    json r = json::array();
    for (Eigen::Index k = 0; k < M.cols(); ++k) r.push_back(M(i, k));
    a.push_back(std::move(r));
  }
  return a;
}

json rows_to_json(const Eigen::MatrixXi& M) {
  json a = json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    json r = json::array();
    for (Eigen::Index k = 0; k < M.cols(); ++k) r.push_back(M(i, k));
    a.push_back(std::move(r));
  }
  return a;
}

Eigen::MatrixXd rows_from_json_d(const json& j, int cols, const std::string& path,
                                 const std::string& what) {
  if (!j.is_array()) throw InvalidInputError(path, what + " must be an array");
  Eigen::MatrixXd M(static_cast<Eigen::Index>(j.size()), cols);
  for (size_t i = 0; i < j.size(); ++i) {
    const json& r = j[i];
    if (!r.is_array() || static_cast<int>(r.size()) != cols)
      throw InvalidInputError(path, what + "[" + std::to_string(i) + "] must be an array of " +
                                        std::to_string(cols) + " numbers");
    for (int k = 0; k < cols; ++k) {
      if (!r[static_cast<size_t>(k)].is_number())
        throw InvalidInputError(path, what + "[" + std::to_string(i) + "] is not numeric");
      const double x = r[static_cast<size_t>(k)].get<double>();
      if (!std::isfinite(x))
        throw InvalidInputError(path, what + "[" + std::to_string(i) + "] is not finite");
      M(static_cast<Eigen::Index>(i), k) = x;
    }
  }
  return M;
}

Eigen::MatrixXi rows_from_json_i(const json& j, int cols, const std::string& path,
                                 const std::string& what) {
  if (!j.is_array()) throw InvalidInputError(path, what + " must be an array");
  Eigen::MatrixXi M(static_cast<Eigen::Index>(j.size()), cols);
  for (size_t i = 0; i < j.size(); ++i) {
    const json& r = j[i];
    if (!r.is_array() || static_cast<int>(r.size()) != cols)
      throw InvalidInputError(path, what + "[" + std::to_string(i) + "] must be an array of " +
                                        std::to_string(cols) + " integers");
    for (int k = 0; k < cols; ++k) {
      if (!r[static_cast<size_t>(k)].is_number_integer())
        throw InvalidInputError(path, what + "[" + std::to_string(i) + "] is not an integer");
      M(static_cast<Eigen::Index>(i), k) = json_int(r[static_cast<size_t>(k)]);
    }
  }
  return M;
}

namespace {

json stats_to_json(const EmbedSideStats& s) {
  return {{"vertices", s.vertices},
          {"faces", s.faces},
          {"temporary_vertices", s.temporary_vertices},
          {"circle_vertices", s.circle_vertices},
          {"flipped", s.flipped},
          {"degenerate", s.degenerate},
          {"floored_weights", s.floored_weights},
          {"l2_stretch_initial", s.l2_stretch_initial},
          {"l2_stretch_final", s.l2_stretch_final},
          {"iterations", s.iterations},
          {"stop_reason", s.stop_reason}};
}

EmbedSideStats stats_from_json(const json& j) {
  EmbedSideStats s;
  s.vertices = json_int_value(j, "vertices", 0);
  s.faces = json_int_value(j, "faces", 0);
  s.temporary_vertices = json_int_value(j, "temporary_vertices", 0);
  s.circle_vertices = json_int_value(j, "circle_vertices", 0);
  s.flipped = json_int_value(j, "flipped", 0);
  s.degenerate = json_int_value(j, "degenerate", 0);
  s.floored_weights = json_int_value(j, "floored_weights", 0);
  s.l2_stretch_initial = j.value("l2_stretch_initial", 0.0);
  s.l2_stretch_final = j.value("l2_stretch_final", 0.0);
  s.iterations = json_int_value(j, "iterations", 0);
  s.stop_reason = j.value("stop_reason", "");
  return s;
}

json side_to_json(const EmbeddedSide& s) {
  return {{"vertices", s.vertices},         {"temporary_loop", s.temporary_loop},
          {"faces", rows_to_json(s.faces)}, {"global_faces", s.global_faces},
          {"uv", rows_to_json(s.uv)},       {"circle", s.circle},
          {"stats", stats_to_json(s.stats)}};
}

EmbeddedSide side_from_json(const json& j, const std::string& path, const std::string& where,
                            int global_vertices, int global_faces) {
  EmbeddedSide s;
  if (!j.is_object()) throw InvalidInputError(path, where + " must be an object");
  s.vertices = json_ints(require_array(j, path, "vertices"));
  s.temporary_loop = json_ints(require_array(j, path, "temporary_loop"));
  s.faces = rows_from_json_i(require_field(j, path, "faces"), 3, path, where + ".faces");
  s.global_faces = json_ints(require_array(j, path, "global_faces"));
  s.uv = rows_from_json_d(require_field(j, path, "uv"), 2, path, where + ".uv");
  s.circle = json_ints(require_array(j, path, "circle"));
  if (j.contains("stats")) s.stats = stats_from_json(j.at("stats"));
  const int n = static_cast<int>(s.vertices.size());
  auto bad = [&](const std::string& what) { throw InvalidInputError(path, where + ": " + what); };
  if (n < 3) bad("has fewer than 3 vertices");
  if (static_cast<int>(s.temporary_loop.size()) != n)
    bad("temporary_loop length differs from vertices");
  if (s.uv.rows() != n) bad("uv length differs from vertices");
  if (static_cast<int>(s.global_faces.size()) != s.faces.rows())
    bad("global_faces length differs from faces");
  if (s.faces.rows() == 0) bad("has no faces");
  for (int i = 0; i < n; ++i) {
    const int g = s.vertices[static_cast<size_t>(i)];
    if (g < -1 || g >= global_vertices) bad("vertex id " + std::to_string(g) + " out of range");
    if ((g < 0) != (s.temporary_loop[static_cast<size_t>(i)] >= 0))
      bad("temporary_loop must be set exactly for the temporary (-1) vertices");
  }
  if (s.faces.minCoeff() < 0 || s.faces.maxCoeff() >= n)
    bad("a face has a local vertex id out of range");
  for (int f : s.global_faces)
    if (f < -1 || f >= global_faces) bad("global face id " + std::to_string(f) + " out of range");
  if (s.circle.size() < 3) bad("has fewer than 3 circle vertices");
  for (int c : s.circle)
    if (c < 0 || c >= n) bad("circle vertex out of range");
  return s;
}

}  // namespace

json embedding_to_json(const Embedding& e) {
  json parts = json::array();
  for (const auto& p : e.parts) {
    json pj = {{"id", p.id},
               {"source", side_to_json(p.source)},
               {"target", side_to_json(p.target)},
               {"matching_angles", p.matching_angles},
               {"twist", p.twist}};
    if (!p.twist_energy.empty()) pj["twist_energy"] = p.twist_energy;
    parts.push_back(std::move(pj));
  }
  return {{"schema", schema_tag("embedding", kEmbeddingSchemaMajor)},
          {"source_mesh", {{"vertices", e.source_vertices}, {"faces", e.source_faces}}},
          {"target_mesh", {{"vertices", e.target_vertices}, {"faces", e.target_faces}}},
          {"parts", std::move(parts)}};
}

Embedding embedding_from_json(const json& doc, const std::string& path) {
  return parse_fields(path, [&] {
    Embedding e;
    const json& sm = require_field(doc, path, "source_mesh");
    const json& tm = require_field(doc, path, "target_mesh");
    e.source_vertices = json_int(sm.at("vertices"));
    e.source_faces = json_int(sm.at("faces"));
    e.target_vertices = json_int(tm.at("vertices"));
    e.target_faces = json_int(tm.at("faces"));
    const json& parts = require_array(doc, path, "parts");
    if (parts.empty()) throw InvalidInputError(path, "has no parts");
    for (size_t i = 0; i < parts.size(); ++i) {
      const json& pj = parts[i];
      EmbeddedPart p;
      p.id = json_int(pj.at("id"));
      if (p.id != static_cast<int>(i))
        throw InvalidInputError(path, "parts[" + std::to_string(i) + "] has id " +
                                          std::to_string(p.id) + " (ids must be 0..n-1 in order)");
      const std::string where = "parts[" + std::to_string(i) + "]";
      p.source = side_from_json(require_field(pj, path, "source"), path, where + ".source",
                                e.source_vertices, e.source_faces);
      p.target = side_from_json(require_field(pj, path, "target"), path, where + ".target",
                                e.target_vertices, e.target_faces);
      if (pj.contains("matching_angles"))
        p.matching_angles = pj.at("matching_angles").get<std::vector<double>>();
      if (pj.contains("twist")) p.twist = pj.at("twist").get<double>();
      if (pj.contains("twist_energy"))
        p.twist_energy = pj.at("twist_energy").get<std::vector<double>>();
      e.parts.push_back(std::move(p));
    }
    return e;
  });
}

}  // namespace xparam
