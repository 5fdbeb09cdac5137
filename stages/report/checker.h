// The 3D solid checkerboard of the thesis' transfer figures (Figs. 4.7-4.40) and the geometry
// to draw it crisply: every triangle is cut along the cell planes of the checker evaluated at an
// "image" position per vertex (the vertex itself for the target, its image under the map for the
// source), so each piece lies in one cell and gets that cell's colour. Pieces are returned as a
// triangle soup with interpolated smooth normals; shade_soup lights it for one view (a headlight
// like the rasterizer's), so the checker edges stay sharp while the surface looks smooth.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "common/mesh.h"
#include "common/rasterizer.h"

namespace xparam {

/// A solid checkerboard: cells are axis-aligned cubes of side `cell` starting at `origin`;
/// cell (i, j, k) is light when i + j + k is even, dark when odd.
struct SolidChecker {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double cell = 1.0;  ///< cube side length (> 0)
  /// true: dark cells are tinted by the position of the cell centre along `axis` (hue from
  /// red at axis_lo through yellow, green, cyan to blue at axis_hi), so that a cell displaced by
  /// the map is recognisable; false: the classic two-tone board.
  bool coded = true;
  int axis = 0;
  double axis_lo = 0, axis_hi = 1;
  Eigen::Vector3d light = Eigen::Vector3d(0.95, 0.95, 0.93);
  Eigen::Vector3d dark = Eigen::Vector3d(0.22, 0.22, 0.25);  ///< dark colour when !coded

  /// Integer cell coordinates floor((p - origin) / cell).
  Eigen::Vector3i cell_index(const Eigen::Vector3d& p) const;
  /// 0 (light) or 1 (dark).
  int parity(const Eigen::Vector3d& p) const;
  /// Colour of a cell / of the cell holding p (RGB in [0,1]).
  Eigen::Vector3d cell_color(const Eigen::Vector3i& c) const;
  Eigen::Vector3d color(const Eigen::Vector3d& p) const;
};

/// The checker on `target`'s bounding box: origin = bbox min, cell = bbox diagonal / repeat,
/// coded along the longest bbox axis. Throws AlgorithmError for repeat <= 0 or an empty mesh.
SolidChecker make_solid_checker(const Mesh& target, double repeat, bool coded = true);

/// Area-weighted unit vertex normals of a mesh (#V by 3; zero for isolated vertices).
Eigen::MatrixXd vertex_normals(const Mesh& mesh);

/// A triangle soup: corner k of triangle t is row 3 t + k of each array.
struct ShadedSoup {
  Eigen::MatrixXd V;       ///< #3T by 3 corner positions
  Eigen::MatrixXd N;       ///< #3T by 3 corner normals (unit)
  Eigen::MatrixXd albedo;  ///< #3T by 3 corner colours in [0,1]
  std::vector<int> face;   ///< #T: the mesh face each triangle comes from
  int triangles() const { return static_cast<int>(face.size()); }
};

/// Cuts every face of `mesh` along the checker's cell planes evaluated at `image` (#V by 3,
/// positions linear over each face) and colours each piece with the cell of its image centroid.
/// A face whose image crosses more than `max_planes` planes along one axis is not cut along
/// that axis (a wildly stretched image; its colour then comes from the piece centroids).
/// Throws AlgorithmError when image has the wrong size.
ShadedSoup checker_soup(const Mesh& mesh, const Eigen::MatrixXd& image, const SolidChecker& checker,
                        int max_planes = 64);

/// Faces subdivided `n` x `n` (n >= 1) into a soup with interpolated normals; `albedo_at(face,
/// bary)` gives the colour of each sub-triangle (evaluated at its centroid).
template <typename AlbedoFn>
ShadedSoup subdivided_soup(const Mesh& mesh, int n, AlbedoFn&& albedo_at);

/// A soup in plain per-face colours (no cutting), e.g. for part or flip colours.
ShadedSoup face_color_soup(const Mesh& mesh, const Eigen::MatrixXd& face_colors);

/// The soup as an unlit RenderMesh whose corner colours carry the lighting of `view` (the
/// rasterizer's light model and parameters from `options`), so that per-piece colours with
/// smooth normals render smooth.
RenderMesh shade_soup(const ShadedSoup& soup, const View& view, const RenderOptions& options);

// ---------------------------------------------------------------------------------------------

template <typename AlbedoFn>
ShadedSoup subdivided_soup(const Mesh& mesh, int n, AlbedoFn&& albedo_at) {
  if (n < 1) n = 1;
  const Eigen::MatrixXd VN = vertex_normals(mesh);
  const int per_face = n * n;
  const Eigen::Index T = static_cast<Eigen::Index>(mesh.num_faces()) * per_face;
  ShadedSoup s;
  s.V.resize(3 * T, 3);
  s.N.resize(3 * T, 3);
  s.albedo.resize(3 * T, 3);
  s.face.resize(static_cast<size_t>(T));
  Eigen::Index t = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d p[3] = {mesh.V.row(mesh.F(f, 0)).transpose(),
                                  mesh.V.row(mesh.F(f, 1)).transpose(),
                                  mesh.V.row(mesh.F(f, 2)).transpose()};
    const Eigen::Vector3d q[3] = {VN.row(mesh.F(f, 0)).transpose(),
                                  VN.row(mesh.F(f, 1)).transpose(),
                                  VN.row(mesh.F(f, 2)).transpose()};
    auto corner = [&](Eigen::Index row, int i, int j) {
      const Eigen::Vector3d b(double(n - i - j) / n, double(i) / n, double(j) / n);
      s.V.row(row) = (b[0] * p[0] + b[1] * p[1] + b[2] * p[2]).transpose();
      Eigen::Vector3d nn = b[0] * q[0] + b[1] * q[1] + b[2] * q[2];
      if (nn.norm() > 0) nn.normalize();
      s.N.row(row) = nn.transpose();
      return b;
    };
    auto emit = [&](int i0, int j0, int i1, int j1, int i2, int j2) {
      const Eigen::Vector3d b =
          (corner(3 * t, i0, j0) + corner(3 * t + 1, i1, j1) + corner(3 * t + 2, i2, j2)) / 3.0;
      const Eigen::Vector3d c = albedo_at(f, b);
      for (int k = 0; k < 3; ++k) s.albedo.row(3 * t + k) = c.transpose();
      s.face[static_cast<size_t>(t)] = f;
      ++t;
    };
    for (int i = 0; i < n; ++i)
      for (int j = 0; i + j < n; ++j) {
        emit(i, j, i + 1, j, i, j + 1);
        if (i + j + 1 < n) emit(i + 1, j, i + 1, j + 1, i, j + 1);
      }
  }
  return s;
}

}  // namespace xparam
