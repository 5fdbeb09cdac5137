// xparam-render: headless software rendering of a mesh (and optionally its skeleton) to PNG.
#include <stdexcept>

#include "common/cli.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/mesh_io.h"
#include "common/rasterizer.h"
#include "stages/render/render.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp stage("xparam-render",
                 "Renders a mesh from fixed world-axis views (orthographic, several views side by "
                 "side) into one PNG, without a display. Vertex colours come from the mesh file "
                 "(PLY, COFF) or from --colors-from; --skeleton draws a skeleton document's edges "
                 "and nodes on top of a translucent surface.");
  std::string mesh_path, out_path, colors_path, skeleton_path;
  RenderStageOptions o;
  stage.add_input("--mesh", mesh_path, "Mesh to draw (.off .ply .obj .stl)");
  stage.add_input("--colors-from", colors_path,
                  "Take per-vertex colours from this mesh file (PLY or COFF, same vertex count)",
                  false);
  stage.add_input("--skeleton", skeleton_path, "Skeleton document (xparam.skeleton/1) to overlay",
                  false);
  stage.add_output("--out", out_path, "PNG image to write");
  stage
      .add_param("--views", o.views,
                 "Comma-separated views: front (camera at +Z), back, side (+X), left, top (+Y), "
                 "bottom, iso")
      ->check([](const std::string& v) -> std::string {
        try {
          parse_views(v);
        } catch (const std::invalid_argument& e) {
          return e.what();
        }
        return "";
      });
  stage.add_param("--width", o.width, "Image width in pixels (all views together)")
      ->check(CLI::Range(16, 16384));
  stage.add_param("--height", o.height, "Image height in pixels")->check(CLI::Range(16, 16384));
  stage
      .add_param("--alpha", o.alpha,
                 "Surface opacity in [0,1]; -1: 1, or 0.35 when --skeleton is given")
      ->check([](const std::string& v) -> std::string {
        try {
          const double a = std::stod(v);
          if (a == -1.0 || (a >= 0.0 && a <= 1.0)) return "";
        } catch (const std::exception&) {
        }
        return "must be in [0,1] (or -1 for the default)";
      });
  stage.add_flag_param("--labels", o.labels, "Number the skeleton's terminals and junctions");
  stage.add_flag_param("--titles,!--no-titles", o.titles,
                       "Write the view names into the panels (with several views)");
  stage.add_param("--supersample", o.supersample, "Antialiasing samples per pixel along x and y")
      ->check(CLI::Range(1, 4));

  return stage.run(argc, argv, [&] {
    Stopwatch clock;
    // Relaxed only in what it refuses (several components, open boundaries), so every mesh the
    // pipeline accepts gets exactly the default repair and vertex order.
    MeshLoadOptions load;
    load.require_single_component = false;
    load.require_closed = false;
    const RawMesh raw = read_mesh_raw(mesh_path);
    const LoadedMesh lm = validate_and_repair(raw, mesh_path, load);
    if (lm.report.changed()) log_verbose(mesh_path + ": " + lm.report.summary());

    RenderInputs in;
    in.mesh = lm.mesh;
    if (!colors_path.empty()) {
      const RawMesh source = read_mesh_raw(colors_path);
      if (source.colors.empty())
        throw InvalidInputError(colors_path,
                                "has no per-vertex colours (PLY red/green/blue or COFF)");
      in.vertex_colors =
          match_vertex_colors(source.colors, lm.mesh, lm.report.file_vertices, colors_path);
    } else if (!raw.colors.empty()) {
      in.vertex_colors =
          match_vertex_colors(raw.colors, lm.mesh, lm.report.file_vertices, mesh_path);
    }
    if (!skeleton_path.empty())
      in.skeleton =
          skeleton_graph_from_json(read_json_document(skeleton_path, "skeleton", 1), skeleton_path);

    const double t_load = clock.seconds();
    const Image image = run_render(o, in);
    log_verbose("loaded in " + std::to_string(t_load) + " s, rendered in " +
                std::to_string(clock.seconds() - t_load) + " s");
    write_png(out_path, image);
    log_info("wrote " + out_path + " (" + std::to_string(image.width) + "x" +
             std::to_string(image.height) + ", " + o.views + ") in " +
             std::to_string(clock.seconds()).substr(0, 5) + " s");
  });
}
