// xparam-report: one HTML page (plus PNGs beside it) that shows a pipeline run so that a person
// can judge the map: the checkerboard transfer of the thesis (a 3D solid checker on the target,
// the source painted with the checker colour of each point's image), flipped image triangles,
// skeletons with the matched feature nodes numbered alike, the parts coloured alike, every part
// pair's disks, a ground-truth error heat map when per-vertex errors are given, the metrics, and
// every stage's tool, version, parameters and inputs from the provenance blocks. Optionally it
// exports the source as a textured OBJ (texture coordinates pulled back from the target's
// part-disk atlas, see atlas.h).
#pragma once

#include <Eigen/Dense>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/embedding_io.h"
#include "common/json_io.h"
#include "common/map_io.h"
#include "common/mesh.h"
#include "common/partmap_io.h"
#include "common/parts.h"
#include "common/rasterizer.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "stages/report/atlas.h"
#include "stages/report/checker.h"

namespace xparam {

struct ReportOptions {
  /// Checker cells along the target's bounding-box diagonal (cell side = diagonal / repeat).
  double repeat = 8;
  /// "coded": dark cells tinted by their position along the target's longest axis (a displaced
  /// cell is recognisable); "classic": two-tone board.
  std::string checker = "coded";
  /// Views of every surface figure (each mesh fitted to its own bounding box).
  std::string views = "front,side,top";
  int panel_width = 560;  ///< pixels of one mesh panel
  int panel_height = 400;
  int disk_panel = 280;     ///< pixels of one (square) disk panel
  int supersample = 2;      ///< antialiasing samples per pixel along x and y
  int texture_size = 2048;  ///< width of the baked part-disk atlas texture
  /// Each source face is split n x n to preview the pulled-back texture.
  int preview_subdivision = 4;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ReportOptions, repeat, checker, views, panel_width, panel_height,
                                   disk_panel, supersample, texture_size, preview_subdivision)

/// The files of one run. Required: out_dir, source_mesh, target_mesh, map. The three skeleton
/// files go together, as do embedding + partmap; everything else is optional.
struct ReportFiles {
  std::string out_dir;
  std::string source_mesh, target_mesh, map;
  std::string parts;
  std::string source_skel, target_skel, match;
  std::string embedding, partmap;
  std::string smoothed;  ///< only its provenance is shown
  std::string metrics;
  /// Text, one value per source vertex ("nan" for none): e.g. geodesic error to the truth
  /// (xparam-evaluate --errors-out). Its leading '#' lines describe the values; the heat map's
  /// caption quotes them.
  std::string ground_truth_errors;
  /// Folder of per-stage wall times (Makefile.pipeline writes OUT/.timings/<stage>.txt: '#'
  /// comment lines, then the seconds). Stage keys: skeletonize-source, skeletonize-target,
  /// skelmatch, segment, embed, relax, smooth, reproject, evaluate. Missing files show "—".
  std::string timings_dir;
  /// Optional textured OBJ of the source (+ .mtl and .png of the same stem beside it), and of
  /// the target with its own atlas coordinates. Need embedding + partmap.
  std::string export_obj, export_target_obj;
};

struct ReportResult {
  std::string index_html;             ///< path written
  std::vector<std::string> images;    ///< PNG file names written into out_dir, in page order
  std::vector<std::string> sections;  ///< section ids on the page
  std::vector<std::string> exported;  ///< OBJ/MTL/PNG paths written
  int flipped_faces = 0;              ///< source faces whose image is flipped (report's check)
  int degenerate_faces = 0;
  int unmapped_uv_faces = -1;      ///< source faces without a chart (-1: no atlas built)
  int approximated_uv_faces = -1;  ///< source faces with snapped corners (CornerUVs)
  int checker_pieces_source = 0, checker_pieces_target = 0;
};

/// Reads the files, renders the figures, writes out_dir/index.html and the PNGs (each
/// atomically, the page last) and the optional exports. Throws UsageError for incomplete file
/// groups, InvalidInputError for unreadable or inconsistent inputs (naming the file),
/// AlgorithmError for rendering failures.
ReportResult run_report(const ReportOptions& options, const ReportFiles& files);

// --- pieces, exposed for tests --------------------------------------------------------------

/// Per source face: its image triangle (the images of its corners) is flipped against the
/// target normal at those images (1), else 0; degenerate (zero-area image) marked in
/// `degenerate` (if given).
std::vector<char> flipped_image_faces(const Mesh& source, const Mesh& target, const SurfaceMap& map,
                                      std::vector<char>* degenerate = nullptr);

/// #V by 3 image positions of the map.
Eigen::MatrixXd map_positions(const SurfaceMap& map);

/// Part id per face from the parts' core faces (-1: none). side: 0 source, 1 target.
std::vector<int> face_parts(const Segmentation& seg, int side, int faces);

/// A grid of panels: one row per view, one column per entry of `column_titles`; panel (r, c)
/// is render_view of scene_for(c, view r), titled "<column title> - <view>".
Image panel_grid(const std::vector<View>& views, const std::vector<std::string>& column_titles,
                 const std::function<RenderScene(int, const View&)>& scene_for, int panel_width,
                 int panel_height, const RenderOptions& render);

/// A title bar with `title` above `image`.
Image titled(const Image& image, const std::string& title);

/// The wall time in a timing file's text (the first number after '#' comment lines), or NaN
/// if there is none.
double parse_timing_seconds(const std::string& text);

/// The text of a file's leading '#' lines, without the '#' and one space, one entry per line.
std::vector<std::string> leading_comments(const std::string& text);

/// Per-line numbers of a text file (one per source vertex; "nan", "-" or empty for none).
/// Throws InvalidInputError(path, ...) for unparsable lines.
Eigen::VectorXd parse_vertex_values(const std::string& text, const std::string& path);

/// Minimal HTML escaping (& < > ").
std::string html_escape(const std::string& s);

}  // namespace xparam
