// The initial disk embeddings of every part pair (schema xparam.embedding/1), written by
// xparam-embed and read by xparam-relax.
//
// Layout (per part, per side "source" / "target"):
//   {"id": k,
//    "source": {"vertices":  [global vertex id per local vertex, -1 for a temporary fan vertex],
//               "temporary_loop": [PartSide::boundaries index a temporary vertex fills, -1 else],
//               "faces":     [[a,b,c], ...]  local triangles (counter-clockwise in uv),
//               "global_faces": [global face id per local triangle, -1 for a fan triangle],
//               "uv":        [[u,v], ...]    one per local vertex, inside the unit disk,
//               "circle":    [local ids on the unit circle, in loop order (counter-clockwise)],
//               "stats":     {...}},
//    "target": {... the same ...},
//    "matching_angles": [angle of each matching point on the circle, radians]}
// The local numbering is the one of common/part_mesh.h build_part_mesh (real vertices in
// ascending global id, then one temporary vertex per closed loop), so a reader can rebuild the
// local meshes from parts.json and check they agree.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"

namespace xparam {

/// What the embedding of one side of one part did.
struct EmbedSideStats {
  int vertices = 0;            ///< local vertices (with temporary ones)
  int faces = 0;               ///< local triangles (with fan triangles)
  int temporary_vertices = 0;  ///< closed loops filled
  int circle_vertices = 0;
  int flipped = 0;                ///< flipped triangles in the final uv (0 for a valid result)
  int degenerate = 0;             ///< degenerate triangles in the final uv (0 for a valid result)
  int floored_weights = 0;        ///< mean-value weights raised to the positivity floor
  double l2_stretch_initial = 0;  ///< Sander L2 norm after the mean-value embedding
  double l2_stretch_final = 0;    ///< after the stretch iterations
  int iterations = 0;             ///< accepted stretch (YBS) iterations
  std::string stop_reason;        ///< why the stretch iterations stopped
};

struct EmbeddedSide {
  std::vector<int> vertices;        ///< #local: global vertex id, -1 for a temporary vertex
  std::vector<int> temporary_loop;  ///< #local: boundaries index of the filled loop, or -1
  Eigen::MatrixXi faces;            ///< #local faces by 3 local vertex ids
  std::vector<int> global_faces;    ///< #local faces: global face id, -1 for a fan triangle
  Eigen::MatrixXd uv;               ///< #local by 2 positions in the unit disk
  std::vector<int> circle;          ///< local ids on the unit circle, loop order
  EmbedSideStats stats;
};

struct EmbeddedPart {
  int id = 0;
  EmbeddedSide source, target;
  std::vector<double> matching_angles;  ///< per matching point of the part, radians
  /// Rotation (radians, counter-clockwise) applied to the target disk after the matching points
  /// placed it (embed's twist search; 0: none), so the target's first matching point sits at
  /// matching_angles[0] + twist.
  double twist = 0;
  /// Mean composite distortion before and after the twist (empty: no search was run).
  std::vector<double> twist_energy;
};

struct Embedding {
  std::vector<EmbeddedPart> parts;
  int source_vertices = 0, source_faces = 0;  ///< counts of the (repaired) meshes
  int target_vertices = 0, target_faces = 0;
};

/// The document without provenance: {"schema", "source_mesh", "target_mesh", "parts"}.
json embedding_to_json(const Embedding& embedding);
/// Parses and validates (array lengths consistent, ids in range, uv finite). Throws
/// InvalidInputError(path, ...).
Embedding embedding_from_json(const json& doc, const std::string& path);

constexpr int kEmbeddingSchemaMajor = 1;

/// Helpers shared with partmap_io: Eigen matrices as arrays of rows, and back (with checks).
json rows_to_json(const Eigen::MatrixXd& M);
json rows_to_json(const Eigen::MatrixXi& M);
Eigen::MatrixXd rows_from_json_d(const json& j, int cols, const std::string& path,
                                 const std::string& what);
Eigen::MatrixXi rows_from_json_i(const json& j, int cols, const std::string& path,
                                 const std::string& what);

}  // namespace xparam
