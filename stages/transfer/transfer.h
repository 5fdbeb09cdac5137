// xparam-transfer: carries per-vertex attributes from the target to the source through a map
// (map.json: the image of every source vertex on the target), and landmarks in either direction.
//
// A map.json made with source and target swapped (the inverse map) carries attributes the other
// way, so "back" is the same tool with the other map.
//  - values (colours, UVs, scalar fields: #target vertices by k): every source vertex gets the
//    barycentric interpolation of the values at the corners of its image's target face;
//  - landmarks on the target (vertex ids or 3D points): the source vertex whose image is nearest;
//  - landmarks on the source (vertex ids or 3D points, snapped to the nearest source vertex):
//    their images (target face, barycentric coordinates, position, nearest target vertex).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/map_io.h"
#include "common/mesh.h"

namespace xparam {

/// values: #target V by k. Returns #source V by k, row i = sum_c bary_i[c] * values(F(f_i, c)).
/// Rows of source vertices without an image (target_face -1) are NaN. Throws AlgorithmError
/// when values has the wrong number of rows or the map refers to faces out of range.
Eigen::MatrixXd transfer_vertex_values(const SurfaceMap& map, const Mesh& target,
                                       const Eigen::MatrixXd& values);

/// Values given for the file's `file_vertices` vertices extended to the repaired mesh (load_mesh
/// appends hole-filling vertices): each appended vertex gets the mean of its original
/// neighbours. Values with one row per repaired vertex are returned unchanged. Throws
/// InvalidInputError(path, ...) for any other row count.
Eigen::MatrixXd extend_to_repaired(const Eigen::MatrixXd& values, const Mesh& mesh,
                                   int file_vertices, const std::string& path);

/// Whitespace-separated numbers, one row per line, the same count on every line ('#' starts a
/// comment; blank lines are skipped; "nan" allowed). Throws InvalidInputError(path, ...).
Eigen::MatrixXd parse_value_table(const std::string& text, const std::string& path);
/// One line per row, values separated by one space, 17 significant digits (exact round trip).
std::string format_value_table(const Eigen::MatrixXd& values);

/// A landmark: a vertex id (point = its position) or a free 3D point (vertex = -1).
struct Landmark {
  int vertex = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

/// One landmark per line: a single integer (0-based vertex id of `mesh`) or three numbers (a
/// 3D point). Throws InvalidInputError(path, ...) for other lines or ids out of range.
std::vector<Landmark> parse_landmarks(const std::string& text, const std::string& path,
                                      const Mesh& mesh);

struct SourceLandmark {
  int source_vertex = -1;  ///< the source vertex whose image is nearest
  Eigen::Vector3d image;   ///< that image (on the target)
  double distance = 0;     ///< |image - landmark point|
};

/// For target landmarks: the source vertex whose image is nearest to each point (ties: lowest
/// id). Throws AlgorithmError if no source vertex has an image.
std::vector<SourceLandmark> nearest_source_vertices(const SurfaceMap& map,
                                                    const std::vector<Landmark>& targets);

struct TargetLandmark {
  int source_vertex = -1;  ///< the landmark's source vertex (nearest to a free point)
  int target_face = -1;    ///< its image
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  int nearest_target_vertex = -1;  ///< corner of target_face nearest to position
};

/// For source landmarks: their images. Free points are snapped to the nearest source vertex.
std::vector<TargetLandmark> source_landmark_images(const SurfaceMap& map, const Mesh& source,
                                                   const Mesh& target,
                                                   const std::vector<Landmark>& sources);

/// Text outputs (a '#' header line naming the columns, then one line per landmark).
std::string format_source_landmarks(const std::vector<SourceLandmark>& l, const Mesh& source);
std::string format_target_landmarks(const std::vector<TargetLandmark>& l);

}  // namespace xparam
