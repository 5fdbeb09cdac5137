#include "common/partmap_io.h"

#include <cmath>
#include <utility>

#include "common/embedding_io.h"
#include "common/errors.h"

namespace xparam {
namespace {

json stats_to_json(const PartMapStats& s) {
  return {{"iterations", s.iterations},
          {"best_iteration", s.best_iteration},
          {"converged", s.converged},
          {"stop_reason", s.stop_reason},
          {"mapping_error_initial", s.mapping_error_initial},
          {"mapping_error_final", s.mapping_error_final},
          {"stretch_initial", s.stretch_initial},
          {"stretch_final", s.stretch_final},
          {"energy_initial", s.energy_initial},
          {"energy_final", s.energy_final},
          {"max_displacement_last", s.max_displacement_last},
          {"flipped", s.flipped},
          {"degenerate", s.degenerate},
          {"floored_weights", s.floored_weights},
          {"outside_vertices", s.outside_vertices},
          {"temporary_images", s.temporary_images},
          {"target_relaxed", s.target_relaxed},
          {"target_mapping_error_initial", s.target_mapping_error_initial},
          {"target_mapping_error_final", s.target_mapping_error_final},
          {"target_stretch_initial", s.target_stretch_initial},
          {"target_stretch_final", s.target_stretch_final}};
}

PartMapStats stats_from_json(const json& j) {
  PartMapStats s;
  s.iterations = json_int_value(j, "iterations", 0);
  s.best_iteration = json_int_value(j, "best_iteration", 0);
  s.converged = j.value("converged", false);
  s.stop_reason = j.value("stop_reason", "");
  s.mapping_error_initial = j.value("mapping_error_initial", 0.0);
  s.mapping_error_final = j.value("mapping_error_final", 0.0);
  s.stretch_initial = j.value("stretch_initial", 0.0);
  s.stretch_final = j.value("stretch_final", 0.0);
  s.energy_initial = j.value("energy_initial", 0.0);
  s.energy_final = j.value("energy_final", 0.0);
  s.max_displacement_last = j.value("max_displacement_last", 0.0);
  s.flipped = json_int_value(j, "flipped", 0);
  s.degenerate = json_int_value(j, "degenerate", 0);
  s.floored_weights = json_int_value(j, "floored_weights", 0);
  s.outside_vertices = json_int_value(j, "outside_vertices", 0);
  s.temporary_images = json_int_value(j, "temporary_images", 0);
  s.target_relaxed = j.value("target_relaxed", false);
  s.target_mapping_error_initial = j.value("target_mapping_error_initial", 0.0);
  s.target_mapping_error_final = j.value("target_mapping_error_final", 0.0);
  s.target_stretch_initial = j.value("target_stretch_initial", 0.0);
  s.target_stretch_final = j.value("target_stretch_final", 0.0);
  return s;
}

}  // namespace

json partmap_to_json(const PartMapSet& m) {
  json parts = json::array();
  for (const auto& p : m.parts) {
    Eigen::MatrixXd bary(static_cast<Eigen::Index>(p.bary.size()), 3);
    for (size_t i = 0; i < p.bary.size(); ++i)
      bary.row(static_cast<Eigen::Index>(i)) = p.bary[i].transpose();
    parts.push_back({{"id", p.id},
                     {"vertices", p.vertices},
                     {"uv", rows_to_json(p.uv)},
                     {"target_face", p.target_face},
                     {"bary", rows_to_json(bary)},
                     {"local_face", p.local_face},
                     {"point", rows_to_json(p.point)},
                     {"outside", p.outside},
                     {"target_vertices", p.target_vertices},
                     {"target_faces", rows_to_json(p.target_faces)},
                     {"target_uv", rows_to_json(p.target_uv)},
                     {"stats", stats_to_json(p.stats)}});
  }
  return {{"schema", schema_tag("partmap", kPartMapSchemaMajor)},
          {"source_mesh", {{"vertices", m.source_vertices}, {"faces", m.source_faces}}},
          {"target_mesh", {{"vertices", m.target_vertices}, {"faces", m.target_faces}}},
          {"parts", std::move(parts)}};
}

PartMapSet partmap_from_json(const json& doc, const std::string& path) {
  return parse_fields(path, [&] {
    PartMapSet m;
    const json& sm = require_field(doc, path, "source_mesh");
    const json& tm = require_field(doc, path, "target_mesh");
    m.source_vertices = json_int(sm.at("vertices"));
    m.source_faces = json_int(sm.at("faces"));
    m.target_vertices = json_int(tm.at("vertices"));
    m.target_faces = json_int(tm.at("faces"));
    const json& parts = require_array(doc, path, "parts");
    if (parts.empty()) throw InvalidInputError(path, "has no parts");
    for (size_t k = 0; k < parts.size(); ++k) {
      const json& pj = parts[k];
      const std::string where = "parts[" + std::to_string(k) + "]";
      auto bad = [&](const std::string& what) {
        throw InvalidInputError(path, where + ": " + what);
      };
      PartMap p;
      p.id = json_int(pj.at("id"));
      if (p.id != static_cast<int>(k)) bad("id must be " + std::to_string(k));
      p.vertices = json_ints(require_array(pj, path, "vertices"));
      const int n = static_cast<int>(p.vertices.size());
      p.uv = rows_from_json_d(require_field(pj, path, "uv"), 2, path, where + ".uv");
      p.target_face = json_ints(require_array(pj, path, "target_face"));
      Eigen::MatrixXd bary =
          rows_from_json_d(require_field(pj, path, "bary"), 3, path, where + ".bary");
      p.local_face = json_ints(require_array(pj, path, "local_face"));
      p.point = rows_from_json_d(require_field(pj, path, "point"), 3, path, where + ".point");
      p.outside = require_array(pj, path, "outside").get<std::vector<double>>();
      p.target_vertices = json_ints(require_array(pj, path, "target_vertices"));
      p.target_faces = rows_from_json_i(require_field(pj, path, "target_faces"), 3, path,
                                        where + ".target_faces");
      p.target_uv =
          rows_from_json_d(require_field(pj, path, "target_uv"), 2, path, where + ".target_uv");
      if (pj.contains("stats")) p.stats = stats_from_json(pj.at("stats"));
      if (p.uv.rows() != n || static_cast<int>(p.target_face.size()) != n || bary.rows() != n ||
          static_cast<int>(p.local_face.size()) != n || p.point.rows() != n ||
          static_cast<int>(p.outside.size()) != n)
        bad("per-vertex arrays differ in length from vertices");
      const int m_local = static_cast<int>(p.target_vertices.size());
      if (p.target_uv.rows() != m_local) bad("target_uv differs in length from target_vertices");
      for (int g : p.target_vertices)
        if (g < -1 || g >= m.target_vertices) bad("target vertex id out of range");
      if (p.target_faces.rows() > 0 &&
          (p.target_faces.minCoeff() < 0 || p.target_faces.maxCoeff() >= m_local))
        bad("target_faces has a local id out of range");
      for (int i = 0; i < n; ++i) {
        const int g = p.vertices[static_cast<size_t>(i)];
        if (g < -1 || g >= m.source_vertices) bad("source vertex id out of range");
        const int f = p.target_face[static_cast<size_t>(i)];
        if (f < -1 || f >= m.target_faces) bad("target face id out of range");
        const int lf = p.local_face[static_cast<size_t>(i)];
        if (lf < 0 || lf >= p.target_faces.rows()) bad("local_face out of range");
        const Eigen::Vector3d b = bary.row(i).transpose();
        if (b.minCoeff() < -1e-9 || std::abs(b.sum() - 1) > 1e-6)
          bad("bary[" + std::to_string(i) + "] is not a barycentric coordinate triple");
        p.bary.push_back(b);
      }
      m.parts.push_back(std::move(p));
    }
    return m;
  });
}

}  // namespace xparam
