// Consistent segmentation of the source and target meshes into disk-like part pairs
// (schema xparam.parts/1).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "common/json_io.h"

namespace xparam {

/// A boundary loop of one part on one mesh.
struct PartBoundary {
  /// Mesh vertex ids in loop order, oriented so the part lies to the LEFT when walking the loop
  /// on the outward-oriented surface (i.e. the order of the part's boundary half-edges).
  std::vector<int> vertices;
  int cut = -1;  ///< id of the cut this loop comes from
  /// true: the loop that goes to the unit circle in the disk embedding (exactly one per side).
  /// false: closed for the embedding by a fan of triangles over one temporary vertex.
  bool open = false;
};

struct PartSide {
  std::vector<int> nodes;       ///< skeleton node ids of this skeleton piece (sorted)
  std::vector<int> core_faces;  ///< faces of the part before growing (sorted)
  std::vector<int> faces;       ///< core + overlap band, after boundary refinement (sorted)
  std::vector<PartBoundary> boundaries;  ///< boundary loops of `faces`
};

/// A pair of corresponding boundary vertices on the OPEN loops of a part pair: the embedding
/// puts both at the same angle on the circle.
struct MatchingPoint {
  int source_vertex = -1;
  int target_vertex = -1;
  std::string origin = "auto";  ///< "auto" or "user"
  int cut = -1;                 ///< the cut whose loops they lie on (the part's open cut)
};

struct Part {
  int id = 0;
  PartSide source;
  PartSide target;
  std::vector<MatchingPoint> matching_points;  ///< 1 or 2, on the open loops
  int open_cut = -1;                           ///< the cut whose loops are open on both sides
};

/// Where a skeleton path was cut, on both skeletons.
struct SkeletonCut {
  int id = 0;
  int source_node = -1;
  int target_node = -1;
  std::array<int, 2> parts = {-1, -1};  ///< the two parts it separates
  /// The exact cut point on each skeleton: branch id and arc length along it.
  int source_branch = -1, target_branch = -1;
  double source_t = 0, target_t = 0;
};

struct Segmentation {
  std::vector<Part> parts;
  std::vector<SkeletonCut> cuts;
  int source_vertices = 0, source_faces = 0;  ///< counts of the (repaired) meshes
  int target_vertices = 0, target_faces = 0;
};

json segmentation_to_json(const Segmentation& seg);
/// Parses and validates (ids in range, one open loop per side, faces sorted and unique).
Segmentation segmentation_from_json(const json& doc, const std::string& path);

constexpr int kPartsSchemaMajor = 1;

}  // namespace xparam
