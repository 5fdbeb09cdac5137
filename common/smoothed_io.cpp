#include "common/smoothed_io.h"

#include <utility>

#include "common/errors.h"

namespace xparam {

json smoothed_to_json(const SmoothedPositions& s) {
  json pos = json::array();
  for (int i = 0; i < s.position.rows(); ++i)
    pos.push_back({s.position(i, 0), s.position(i, 1), s.position(i, 2)});
  return {{"schema", schema_tag("smoothed", kSmoothedSchemaMajor)},
          {"source_mesh", {{"vertices", s.source_vertices}, {"faces", s.source_faces}}},
          {"target_mesh", {{"vertices", s.target_vertices}, {"faces", s.target_faces}}},
          {"stats", s.stats},
          {"status", s.status},
          {"position", std::move(pos)}};
}

SmoothedPositions smoothed_from_json(const json& doc, const std::string& path) {
  return parse_fields(path, [&] {
    SmoothedPositions s;
    const json& sm = require_field(doc, path, "source_mesh");
    const json& tm = require_field(doc, path, "target_mesh");
    s.source_vertices = json_int(sm.at("vertices"));
    s.source_faces = json_int(sm.at("faces"));
    s.target_vertices = json_int(tm.at("vertices"));
    s.target_faces = json_int(tm.at("faces"));
    const json& pos = require_array(doc, path, "position");
    s.status = json_ints(require_array(doc, path, "status"));
    if (static_cast<int>(pos.size()) != s.source_vertices ||
        static_cast<int>(s.status.size()) != s.source_vertices)
      throw InvalidInputError(path, "position and status must have one entry per source vertex (" +
                                        std::to_string(s.source_vertices) + ")");
    s.position.resize(s.source_vertices, 3);
    for (int i = 0; i < s.source_vertices; ++i) {
      const json& p = pos[static_cast<size_t>(i)];
      if (!p.is_array() || p.size() != 3)
        throw InvalidInputError(path, "position[" + std::to_string(i) + "] must be [x, y, z]");
      for (int k = 0; k < 3; ++k) s.position(i, k) = p[static_cast<size_t>(k)].get<double>();
      if (!s.position.row(i).allFinite())
        throw InvalidInputError(path, "position[" + std::to_string(i) + "] is not finite");
      if (s.status[static_cast<size_t>(i)] < 0 || s.status[static_cast<size_t>(i)] > 2)
        throw InvalidInputError(path, "status[" + std::to_string(i) + "] must be 0, 1 or 2");
    }
    if (doc.contains("stats")) s.stats = doc["stats"];
    return s;
  });
}

}  // namespace xparam
