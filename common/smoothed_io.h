// Smoothed source-vertex positions near the target surface (schema xparam.smoothed/1), written
// by xparam-smooth and read by xparam-reproject.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"

namespace xparam {

struct SmoothedPositions {
  Eigen::MatrixXd position;   ///< #Vs by 3: deformed position of every source vertex
  /// #Vs: 0 = a single part's image, 1 = blended in an overlap band (solved toward its hint),
  /// 2 = had no image (solved from the shape term alone).
  std::vector<int> status;
  int source_vertices = 0, source_faces = 0;
  int target_vertices = 0, target_faces = 0;
  json stats = json::object();
};

/// The document without provenance.
json smoothed_to_json(const SmoothedPositions& s);
/// Parses and validates (array lengths, finite positions, status in 0..2).
SmoothedPositions smoothed_from_json(const json& doc, const std::string& path);

constexpr int kSmoothedSchemaMajor = 1;

}  // namespace xparam
