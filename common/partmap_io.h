// The relaxed cross-parameterization of every part pair (schema xparam.partmap/1), written by
// xparam-relax and read by xparam-smooth: for every source vertex of a part, where it lands on
// the target surface.
//
// Per part k (parts[k], same order and ids as parts.json), all per-vertex arrays are indexed by
// the part's SOURCE LOCAL vertex i (0 .. n-1, the numbering of embed.json / part_mesh.h):
//   vertices[i]     global source vertex id, or -1 for a temporary fan vertex (skip those)
//   uv[i]           relaxed position in the unit disk
//   target_face[i]  GLOBAL target face holding the image, or -1 when the image lies on a
//                   temporary fan triangle (a closed loop of the target part: no surface there)
//   bary[i]         barycentric coordinates of the image: w.r.t. the corners of the global
//                   target face in the target mesh's order F(target_face, 0..2) when
//                   target_face >= 0, else w.r.t. target_faces[local_face[i]]
//   local_face[i]   triangle of the target part's local mesh (target_faces) holding the image
//   point[i]        the image as a 3D point (on the target's local mesh; for fan triangles
//                   interpolated with the temporary vertex at its loop's centroid)
//   outside[i]      0 if uv[i] is inside the target disk's triangulation; else the distance
//                   (in disk units) by which it was outside and was moved onto the boundary
// plus the target part's local mesh (target_vertices: global target id per target local
// vertex, -1 temporary; target_faces: local triangles; target_uv: the target disk the images
// were located in, relaxed too unless stats.target_relaxed is false) and the statistics.
//
// For the smooth stage: a source vertex g of part k has an image iff some i has
// vertices[i] == g and target_face[i] >= 0; the target point is
// sum_c bary[i][c] * T.V(T.F(target_face[i], c)).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"

namespace xparam {

/// How the relaxation of one part went. Mapping error of vertex i: |p1_i - p2_i| / D with p1_i
/// the target-skeleton point its own skeleton coordinate maps to and p2_i the target-skeleton
/// point of where it lands (eq. 3.9 with j = i); means over the real source vertices.
struct PartMapStats {
  int iterations = 0;      ///< reweighting iterations done
  int best_iteration = 0;  ///< the iteration whose state is output (lowest energy)
  bool converged = false;  ///< stopped by the tolerances (not by the cap)
  std::string stop_reason;
  double mapping_error_initial = 0;  ///< mean mapping error before relaxation
  double mapping_error_final = 0;
  double stretch_initial = 0;  ///< Sander L2 stretch of the source disk, before
  double stretch_final = 0;
  double energy_initial = 0;  ///< see RelaxOptions (stages/relax/relax.h)
  double energy_final = 0;
  double max_displacement_last = 0;  ///< in the last iteration (disk radius 1)
  int flipped = 0;                   ///< flipped triangles of the final source disk (0)
  int degenerate = 0;                ///< degenerate triangles of the final source disk
  int floored_weights = 0;           ///< weights that hit the positivity floor (both disks)
  int outside_vertices = 0;          ///< images moved onto the target disk's boundary
  int temporary_images = 0;          ///< real source vertices whose image is on a fan triangle
  /// Whether the target disk was relaxed too (then target_uv differs from the embedding), and
  /// the target side's mapping error (its vertices against the source skeleton) and stretch.
  bool target_relaxed = false;
  double target_mapping_error_initial = 0;
  double target_mapping_error_final = 0;
  double target_stretch_initial = 0;
  double target_stretch_final = 0;
};

struct PartMap {
  int id = 0;
  std::vector<int> vertices;          ///< #n: global source vertex id, -1 temporary
  Eigen::MatrixXd uv;                 ///< #n by 2 relaxed source disk positions
  std::vector<int> target_face;       ///< #n: global target face, -1 = on a fan triangle
  std::vector<Eigen::Vector3d> bary;  ///< #n barycentric coordinates (see the file comment)
  std::vector<int> local_face;        ///< #n: target local triangle
  Eigen::MatrixXd point;              ///< #n by 3 image positions on the target
  std::vector<double> outside;        ///< #n: distance outside the target disk, 0 inside
  std::vector<int> target_vertices;   ///< #m: global target vertex per target local vertex
  Eigen::MatrixXi target_faces;       ///< target local triangles (#tf by 3)
  Eigen::MatrixXd target_uv;          ///< #m by 2 target disk positions the images refer to
  PartMapStats stats;
};

struct PartMapSet {
  std::vector<PartMap> parts;
  int source_vertices = 0, source_faces = 0;  ///< counts of the (repaired) meshes
  int target_vertices = 0, target_faces = 0;
};

/// The document without provenance: {"schema", "source_mesh", "target_mesh", "parts"}.
json partmap_to_json(const PartMapSet& maps);
/// Parses and validates (lengths consistent, ids in range, barycentric coordinates finite,
/// non-negative and summing to 1 within 1e-6). Throws InvalidInputError(path, ...).
PartMapSet partmap_from_json(const json& doc, const std::string& path);

constexpr int kPartMapSchemaMajor = 1;

}  // namespace xparam
