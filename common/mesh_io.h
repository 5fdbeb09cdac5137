// Reading and writing meshes. Reading fills a raw polygon soup so that nothing is dropped or
// re-ordered before validation: OFF, OBJ and PLY (ASCII, binary little/big endian) with our own
// bounds-checked parsers (every count in a header is checked against the file size before
// anything is allocated), STL through OpenMesh's reader. Writing is our own (deterministic,
// atomic).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "common/mesh.h"

namespace xparam {

/// Polygon soup exactly as in the file: vertices in file order, faces as index lists.
struct RawMesh {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int>> faces;
  /// Per-vertex colours in [0,1], one per point, when the file has them (PLY red/green/blue,
  /// 8-bit precision; COFF/CNOFF: integer values are read as 0..255, decimals as 0..1); empty
  /// otherwise.
  std::vector<Eigen::Vector3d> colors;
};

/// Reads any supported format (by extension: .off .obj .ply .stl, case-insensitive).
/// Throws InvalidInputError(path, ...) (a one-line message naming the file) for a missing,
/// empty, unsupported, unparsable or truncated file, and for a header announcing more elements
/// than the file can hold.
RawMesh read_mesh_raw(const std::string& path);

/// Optional per-element data for writing.
struct MeshWriteOptions {
  /// #V by 3 colours in [0,1] (empty: none). PLY and OFF (COFF) only.
  Eigen::MatrixXd vertex_colors;
  /// PLY only: extra edge elements (#E by 2 vertex indices), e.g. a skeleton.
  Eigen::MatrixXi edges;
  bool binary = false;  ///< PLY only: binary_little_endian instead of ASCII.
};

/// Writes `mesh` atomically; the format follows the extension (.off .obj .ply .stl).
void write_mesh(const std::string& path, const Mesh& mesh,
                const MeshWriteOptions& options = MeshWriteOptions());

/// Writes a PLY with only vertices and edges (a curve skeleton), optional vertex colours.
void write_ply_graph(const std::string& path, const Eigen::MatrixXd& points,
                     const Eigen::MatrixXi& edges,
                     const Eigen::MatrixXd& vertex_colors = Eigen::MatrixXd());

/// Lower-case file extension without the dot ("off").
std::string file_extension(const std::string& path);

}  // namespace xparam
