// xparam-evaluate: quality metrics of a cross-parameterization map (schema xparam.metrics/1).
#include "common/atomic_write.h"
#include "common/cli.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/map_io.h"
#include "evaluate.h"
#include "ground_truth.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp app("xparam-evaluate",
               "Measures a cross-parameterization map: coverage, flipped triangles, distortion "
               "(L2 stretch, area, conformal, symmetric Dirichlet), seam continuity (with --parts) "
               "and the geodesic error against a ground truth (with --ground-truth).");
  std::string source_path, target_path, map_path, gt_spec, parts_path, out_path, errors_path;
  EvaluateOptions opt;
  app.add_input("--source-mesh", source_path, "Source mesh (OFF/OBJ/PLY/STL)");
  app.add_input("--target-mesh", target_path, "Target mesh");
  app.add_input("--map", map_path, "The map to evaluate (xparam.map/1)");
  app.add_input("--ground-truth", gt_spec,
                "Ground truth: 'identity', SRC.vts,TGT.vts (1-based lists), a BeCoS text file "
                "(face b0 b1 b2 per source vertex), a vertex-id list, or a map.json",
                false);
  app.add_input("--parts", parts_path, "Segmentation (xparam.parts/1) for seam continuity", false);
  app.add_output("--out", out_path, "Metrics (xparam.metrics/1)");
  app.add_output("--errors-out", errors_path,
                 "Per-vertex ground-truth errors (needs --ground-truth): text, '#' header lines, "
                 "then one value per source vertex in source vertex order ('nan': none), for "
                 "xparam-report --ground-truth-errors. Every vertex with a ground-truth pair is "
                 "evaluated, whatever --samples is; the metrics do not change",
                 false);
  app.add_param("--samples", opt.samples, "Ground-truth pairs evaluated (seeded subset; 0 = all)");
  app.add_param("--seed", opt.seed, "Seed of the ground-truth subset");
  app.add_flag_param("--euclidean", opt.euclidean, "Euclidean instead of geodesic errors");
  app.add_param("--surface-tolerance", opt.surface_tolerance,
                "Coverage: max distance of an image from the target, x target bbox diagonal");
  app.add_param("--heat-time", opt.heat_time, "Geodesics: heat method time step, x h^2");
  app.add_param("--steiner-points", opt.steiner_points,
                "Geodesics: Steiner points per edge of the short-range solver");
  app.add_param("--near-radius", opt.near_radius,
                "Geodesics: pairs closer than this many mean edge lengths use the Steiner graph");
  std::string errors_distance = "euclidean";
  app.add_param(
         "--errors-distance", errors_distance,
         "--errors-out values: euclidean (every vertex, fast) or geodesic (every vertex "
         "with the metrics' solver, the sampled ones equal to the metrics; horse 19k: "
         "+22 s instead of +0.002 s). Not in the provenance: metrics.json does not depend on "
         "it")
      ->check(CLI::IsMember({"euclidean", "geodesic"}));
  app.add_param("--threads", opt.threads, "Threads (0 = all cores; results do not depend on it)");

  return app.run(argc, argv, [&]() {
    if (opt.samples < 0) throw UsageError("--samples must be >= 0");
    if (opt.steiner_points < 0 || opt.steiner_points > 64)
      throw UsageError("--steiner-points must be in 0..64");
    if (!(opt.near_radius >= 0.0)) throw UsageError("--near-radius must be >= 0");
    if (!(opt.heat_time > 0.0)) throw UsageError("--heat-time must be > 0");
    if (!(opt.surface_tolerance >= 0.0)) throw UsageError("--surface-tolerance must be >= 0");
    if (opt.threads < 0) throw UsageError("--threads must be >= 0");
    if (!errors_path.empty() && gt_spec.empty())
      throw UsageError("--errors-out needs --ground-truth");
    opt.vertex_errors = !errors_path.empty();
    opt.vertex_errors_geodesic = errors_distance == "geodesic";

    Stopwatch sw;
    const LoadedMesh source = load_mesh(source_path, MeshLoadOptions());
    const LoadedMesh target = load_mesh(target_path, MeshLoadOptions());
    const json map_doc = read_json_document(map_path, "map", kMapSchemaMajor);
    require_made_from(map_doc, map_path, "source_mesh", source_path, source.sha256);
    require_made_from(map_doc, map_path, "target_mesh", target_path, target.sha256);
    const SurfaceMap map = parse_fields(map_path, [&]() {
      return surface_map_from_json(map_doc, map_path, source.mesh.num_vertices(), target);
    });
    GroundTruth gt;
    if (!gt_spec.empty())
      gt = parse_fields(gt_spec, [&]() { return read_ground_truth(gt_spec, source, target); });
    std::vector<int> face_part;
    int overlapping = 0;
    if (!parts_path.empty())
      face_part = parse_fields(parts_path, [&]() {
        return read_face_parts(parts_path, source.mesh.num_faces(), &overlapping);
      });
    log_verbose("inputs read in " + std::to_string(sw.seconds()) + " s");

    const EvaluateResult res =
        run_evaluate(opt, source.mesh, target.mesh, map, gt_spec.empty() ? nullptr : &gt,
                     parts_path.empty() ? nullptr : &face_part);

    Provenance prov("xparam-evaluate", opt);
    prov.add_input("source_mesh", source_path, source.sha256);
    prov.add_input("target_mesh", target_path, target.sha256);
    prov.add_input("map", map_path);
    const std::vector<std::string> gt_files = ground_truth_files(gt_spec);
    if (gt_files.size() == 1) prov.add_input("ground_truth", gt_files[0]);
    if (gt_files.size() == 2) {
      prov.add_input("ground_truth_source", gt_files[0]);
      prov.add_input("ground_truth_target", gt_files[1]);
    }
    if (gt_spec == "identity") prov.set_extra("ground_truth", "identity");
    if (!parts_path.empty()) prov.add_input("parts", parts_path);
    if (source.report.changed()) prov.add_repair("source_mesh", source.report.to_json());
    if (target.report.changed()) prov.add_repair("target_mesh", target.report.to_json());

    json doc = res.metrics;
    doc["schema"] = schema_tag("metrics", kMetricsSchemaMajor);
    if (!parts_path.empty()) doc["seams"]["overlapping_faces"] = overlapping;
    doc["provenance"] = prov.to_json();
    // The errors file first: metrics.json (the make target) is written last.
    if (!errors_path.empty()) write_file_atomic(errors_path, format_vertex_errors(res));
    write_json_document(out_path, doc);

    std::string line = "coverage " + std::to_string(doc["coverage"].get<double>()) + ", flipped " +
                       std::to_string(doc["flipped_count"].get<int>());
    if (doc.contains("ground_truth") && doc["ground_truth"]["mean"].is_number())
      line += ", ground-truth error mean " +
              std::to_string(doc["ground_truth"]["mean"].get<double>()) + " (" +
              std::to_string(doc["ground_truth"]["evaluated"].get<int>()) + " pairs)";
    log_info(line + "; " + std::to_string(sw.seconds()) + " s");
  });
}
