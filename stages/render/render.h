// xparam-render: a mesh (optionally coloured, optionally with its curve skeleton) from fixed
// world-axis views, composited into one PNG.
#pragma once

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/mesh.h"
#include "common/rasterizer.h"

namespace xparam {

struct RenderStageOptions {
  /// Comma-separated views: front (camera at +Z), back, side (+X), left, top (+Y), bottom, iso.
  std::string views = "front,side,iso";
  int width = 800;  ///< whole image (all views), pixels
  int height = 600;
  /// Surface opacity in [0,1]; negative: 1, or 0.35 when a skeleton is drawn.
  double alpha = -1;
  bool labels = false;  ///< number the skeleton's feature nodes (terminals, junctions) by id
  bool titles = true;   ///< write the view names into the panels (when there are several)
  int supersample = 2;  ///< antialiasing: samples per pixel along x and y
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(RenderStageOptions, views, width, height, alpha, labels, titles,
                                   supersample)

/// The public fields of an xparam.skeleton/1 document that the renderer draws.
struct SkeletonGraph {
  std::vector<int> ids;        ///< node id of each row
  Eigen::MatrixXd positions;   ///< #N by 3 node positions
  Eigen::MatrixXi edges;       ///< #E by 2 row indices
  std::vector<int> terminals;  ///< row indices
  std::vector<int> junctions;  ///< row indices
};

/// Reads nodes (id, position), edges ([a, b] node ids), terminals and junctions (node ids; when
/// absent, derived from the node degrees). Throws InvalidInputError(path, ...) naming the field.
SkeletonGraph skeleton_graph_from_json(const json& doc, const std::string& path);

/// Matches colours read from `path` to `mesh` (the repaired mesh, whose first `file_vertices`
/// vertices are the file's): accepted when there is one colour per repaired vertex, or one per
/// file vertex (appended hole-filling vertices then get the mean colour of their neighbours).
/// Returns #V by 3. Throws InvalidInputError(path, ...) for any other count.
Eigen::MatrixXd match_vertex_colors(const std::vector<Eigen::Vector3d>& colors, const Mesh& mesh,
                                    int file_vertices, const std::string& path);

struct RenderInputs {
  Mesh mesh;
  Eigen::MatrixXd vertex_colors;  ///< #V by 3, or empty: a neutral surface colour
  std::optional<SkeletonGraph> skeleton;
};

/// The scene the stage draws: the surface (translucent under a skeleton), skeleton edges and
/// nodes on top, terminals (orange) and junctions (blue) enlarged, optional id labels.
RenderScene build_render_scene(const RenderStageOptions& options, const RenderInputs& inputs);

/// The renderer's options for the stage options (views parsed; throws std::invalid_argument for
/// an unknown view name).
RenderOptions render_options_for(const RenderStageOptions& options);

/// Renders the image. Throws std::invalid_argument for bad options.
Image run_render(const RenderStageOptions& options, const RenderInputs& inputs);

}  // namespace xparam
