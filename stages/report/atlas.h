// A texture atlas of the target built from the pipeline's own parameterization: every target
// part's disk (relaxed.json: target_vertices, target_faces, target_uv) is a chart, the charts are
// packed into a grid of squares, and the 3D solid checker is baked into the texture at the
// surface point of every texel. Texture coordinates of the target follow from its charts; the
// source's per-corner coordinates are pulled back through the map (the chart coordinates of
// each corner's image), so the textured source shows exactly the checker the report draws.
//
// Limitations: the target parts overlap (parts.json overlap bands), so a target face may lie in
// several charts; each face uses one (its core part's when possible). A source face is given the
// chart of its core part when all three corner images lie in that chart (else the first chart
// holding all three); a face with no such chart (it straddles a part boundary wider than the
// overlap band) uses the chart holding most of its corner images and snaps the others to that
// chart's nearest vertex, and is counted. Chart
// borders are texture seams: the colours agree across them (both charts bake the same solid
// checker) but bilinear filtering at a border blends a few texels of dilated padding.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/map_io.h"
#include "common/mesh.h"
#include "common/partmap_io.h"
#include "common/rasterizer.h"
#include "stages/report/checker.h"

namespace xparam {

/// One target part's disk as a chart of the atlas.
struct DiskChart {
  int part = -1;                     ///< part id
  std::vector<int> local_of_vertex;  ///< #target V: local vertex of a global vertex, or -1
  std::vector<int> local_of_face;    ///< #target F: local face of a global face, or -1
  std::vector<int> global_vertex;    ///< #local: global target vertex, -1 temporary
  Eigen::MatrixXi faces;             ///< #local faces by 3
  Eigen::MatrixXd uv;                ///< #local by 2 disk coordinates (unit disk)
  Eigen::Vector2d centre_px;         ///< disk centre in texture pixels (x right, y down)
  double radius_px = 0;              ///< disk radius in texture pixels
};

struct DiskAtlas {
  int width = 0, height = 0;  ///< texture size in pixels
  int columns = 0, cell = 0;  ///< grid layout: charts per row, square cell side in pixels
  std::vector<DiskChart> charts;
  Image texture;
  /// OBJ texture coordinates (u right, v up, [0,1]) of a neutral texel outside every chart.
  Eigen::Vector2d no_uv = Eigen::Vector2d::Zero();
  /// OBJ texture coordinates of disk coordinates `disk` in chart `c`.
  Eigen::Vector2d texture_coord(int c, const Eigen::Vector2d& disk) const;
};

/// Builds the atlas (texture `texture_size` pixels wide, height as the grid needs) and bakes
/// `checker` into it. Throws AlgorithmError for inconsistent part maps (ids out of range).
DiskAtlas build_disk_atlas(const PartMapSet& maps, const Mesh& target, const SolidChecker& checker,
                           int texture_size = 2048);

/// Chart coordinates of the target point (face, bary) in chart `c`, if every corner with a
/// non-negligible weight is a vertex of the chart.
bool chart_coordinates(const DiskChart& chart, const Mesh& target, int face,
                       const Eigen::Vector3d& bary, Eigen::Vector2d* disk);

/// Per-corner texture coordinates of a mesh.
struct CornerUVs {
  Eigen::MatrixXd uv;           ///< #3F by 2, row 3 f + k for corner k of face f
  std::vector<int> face_chart;  ///< #F: chart index used, -1 (no chart: the neutral texel)
  int unmapped = 0;             ///< faces with face_chart -1
  /// Faces whose three corner images lie in no single chart: they use the chart holding most
  /// of them, the other corners take the coordinates of that chart's vertex nearest to their
  /// image (approximate near the chart's border).
  int approximated = 0;
};

/// The target's own coordinates: each face in the chart of preferred_chart[f] (e.g. its core
/// part's chart index; -1: none) if it lies there, else the first chart holding it.
CornerUVs target_corner_uvs(const DiskAtlas& atlas, const Mesh& target,
                            const std::vector<int>& preferred_chart);

/// The source's coordinates pulled back through `map`: corner k of face f gets the chart
/// coordinates of the image of vertex F(f, k), all three in one chart (preferred_chart[f]
/// first; see CornerUVs::approximated when no chart holds all three). `map` must have one entry
/// per source vertex.
CornerUVs source_corner_uvs(const DiskAtlas& atlas, const Mesh& source, const Mesh& target,
                            const SurfaceMap& map, const std::vector<int>& preferred_chart);

/// Bilinear texture lookup at OBJ texture coordinates (clamped to the image).
Eigen::Vector3d sample_texture(const Image& texture, const Eigen::Vector2d& uv);

/// Wavefront OBJ text: `mtllib`, every vertex, one `vt` per face corner (3 #F, in face order),
/// `usemtl`, and `f a/a' b/b' c/c'` (1-based). Locale-independent, 9 significant digits.
std::string textured_obj_text(const Mesh& mesh, const CornerUVs& uvs, const std::string& mtl_file,
                              const std::string& material, const std::string& comment);
/// The matching MTL: one material with map_Kd `texture_file`.
std::string textured_mtl_text(const std::string& material, const std::string& texture_file);

}  // namespace xparam
