// xparam-transfer: carries per-vertex attributes from the target to the source through a map.
#include <Eigen/Dense>

#include "common/atomic_write.h"
#include "common/cli.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/map_io.h"
#include "common/mesh_io.h"
#include "stages/transfer/transfer.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp stage(
      "xparam-transfer",
      "Carries per-vertex attributes from the target to the source through a map (each source "
      "vertex gets the barycentric interpolation at its image): vertex colours of a PLY "
      "(--attribute-ply), any table of numbers with one row per target vertex such as scalar "
      "fields or UVs (--scalars), or landmarks (--landmarks: target vertex ids or 3D points -> "
      "the source vertex whose image is nearest; with --landmarks-from source: source vertex ids "
      "or points -> their images). For the other direction pass the inverse map (made with "
      "source and target swapped) and swap the meshes.");
  std::string map_path, source_path, target_path, ply_path, scalars_path, landmarks_path, out_path;
  std::string landmarks_from = "target";
  stage.add_input("--map", map_path, "The map (xparam.map/1): image of every source vertex");
  stage.add_input("--source-mesh", source_path, "Source mesh of the map");
  stage.add_input("--target-mesh", target_path, "Target mesh of the map");
  stage.add_input("--attribute-ply", ply_path,
                  "Target mesh file with per-vertex colours (PLY red/green/blue or COFF)", false);
  stage.add_input("--scalars", scalars_path,
                  "Text: one row of numbers per target vertex (scalar field, UV, ...)", false);
  stage.add_input("--landmarks", landmarks_path,
                  "Text: one landmark per line, a 0-based vertex id or 'x y z'", false);
  stage.add_output("--out", out_path,
                   "Output: coloured source mesh (.ply/.off) for --attribute-ply; one row per "
                   "source vertex for --scalars; one line per landmark for --landmarks");
  stage
      .add_param("--landmarks-from", landmarks_from,
                 "Which mesh the landmarks are on: target (-> nearest source vertices) or source "
                 "(-> their images on the target)")
      ->check(CLI::IsMember({"target", "source"}));

  return stage.run(argc, argv, [&] {
    const int modes = !ply_path.empty() + !scalars_path.empty() + !landmarks_path.empty();
    if (modes != 1) throw UsageError("give exactly one of --attribute-ply, --scalars, --landmarks");
    if (!ply_path.empty()) {
      const std::string ext = file_extension(out_path);
      if (ext != "ply" && ext != "off")
        throw UsageError("--out must be a .ply or .off file for --attribute-ply");
    }
    Stopwatch clock;
    const LoadedMesh source = load_mesh(source_path, MeshLoadOptions());
    const LoadedMesh target = load_mesh(target_path, MeshLoadOptions());
    const json map_doc = read_json_document(map_path, "map", kMapSchemaMajor);
    require_made_from(map_doc, map_path, "source_mesh", source_path, source.sha256);
    require_made_from(map_doc, map_path, "target_mesh", target_path, target.sha256);
    const SurfaceMap map = parse_fields(map_path, [&] {
      return surface_map_from_json(map_doc, map_path, source.mesh.num_vertices(), target);
    });

    if (!ply_path.empty()) {
      const RawMesh raw = read_mesh_raw(ply_path);
      if (raw.colors.empty())
        throw InvalidInputError(ply_path, "has no per-vertex colours (PLY red/green/blue or COFF)");
      Eigen::MatrixXd colors(static_cast<Eigen::Index>(raw.colors.size()), 3);
      for (size_t i = 0; i < raw.colors.size(); ++i)
        colors.row(static_cast<Eigen::Index>(i)) = raw.colors[i].transpose();
      colors = extend_to_repaired(colors, target.mesh, target.report.file_vertices, ply_path);
      // The colours must belong to this target: same vertex positions.
      const double tol = 1e-6 * bbox_diagonal(target.mesh);
      int moved = 0;
      for (size_t i = 0; i < raw.points.size() && static_cast<int>(i) < target.mesh.num_vertices();
           ++i)
        if ((raw.points[i] - target.mesh.V.row(static_cast<Eigen::Index>(i)).transpose()).norm() >
            tol)
          ++moved;
      if (moved > 0)
        log_warning(ply_path + ": " + std::to_string(moved) +
                    " vertices differ in position from the target mesh; colours are taken by "
                    "vertex index");
      Eigen::MatrixXd out = transfer_vertex_values(map, target.mesh, colors);
      out = out.cwiseMax(0.0).cwiseMin(1.0);
      MeshWriteOptions wo;
      wo.vertex_colors = out;
      write_mesh(out_path, source.mesh, wo);
      log_info("wrote " + out_path + ": colours of " + std::to_string(out.rows()) +
               " source vertices in " + std::to_string(clock.seconds()).substr(0, 5) + " s");
    } else if (!scalars_path.empty()) {
      Eigen::MatrixXd values = parse_value_table(read_file(scalars_path), scalars_path);
      values = extend_to_repaired(values, target.mesh, target.report.file_vertices, scalars_path);
      const Eigen::MatrixXd out = transfer_vertex_values(map, target.mesh, values);
      write_file_atomic(out_path, format_value_table(out));
      log_info("wrote " + out_path + ": " + std::to_string(out.rows()) + " rows of " +
               std::to_string(out.cols()) + " values");
    } else {
      const bool from_target = landmarks_from == "target";
      const std::vector<Landmark> l = parse_landmarks(read_file(landmarks_path), landmarks_path,
                                                      from_target ? target.mesh : source.mesh);
      if (from_target) {
        const auto r = nearest_source_vertices(map, l);
        write_file_atomic(out_path, format_source_landmarks(r, source.mesh));
      } else {
        const auto r = source_landmark_images(map, source.mesh, target.mesh, l);
        write_file_atomic(out_path, format_target_landmarks(r));
      }
      log_info("wrote " + out_path + ": " + std::to_string(l.size()) + " landmarks");
    }
  });
}
