// xparam-report: one HTML page with the figures, metrics and provenance of a pipeline run.
#include "common/cli.h"
#include "common/errors.h"
#include "common/log.h"
#include "stages/report/report.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp stage(
      "xparam-report",
      "Writes OUT_DIR/index.html and PNGs beside it (self-contained, relative links): the "
      "checkerboard transfer (3D solid checker on the target, source painted with the checker "
      "colour of its image), flipped image triangles, skeletons with matched features numbered "
      "alike, parts coloured alike, every part pair's disks, a ground-truth error heat map "
      "(--ground-truth-errors, e.g. from xparam-evaluate --errors-out), the metrics and each "
      "stage's provenance and wall time (--timings-dir). --export-obj writes the source as a "
      "textured OBJ "
      "(+ .mtl, .png) with per-corner texture coordinates pulled back from the target's "
      "part-disk atlas.");
  ReportFiles files;
  ReportOptions o;
  stage.add_output("--out-dir", files.out_dir, "Folder for index.html and the PNGs");
  stage.add_input("--source-mesh", files.source_mesh, "Source mesh (OFF/OBJ/PLY/STL)");
  stage.add_input("--target-mesh", files.target_mesh, "Target mesh");
  stage.add_input("--map", files.map, "The map (xparam.map/1)");
  stage.add_input("--parts", files.parts, "Segmentation (xparam.parts/1)", false);
  stage.add_input("--source-skel", files.source_skel, "Source skeleton (xparam.skeleton/1)", false);
  stage.add_input("--target-skel", files.target_skel, "Target skeleton (xparam.skeleton/1)", false);
  stage.add_input("--match", files.match, "Skeleton correspondence (xparam.match/1)", false);
  stage.add_input("--embedding", files.embedding, "Disk embeddings (xparam.embedding/1)", false);
  stage.add_input("--partmap", files.partmap, "Relaxed part maps (xparam.partmap/1)", false);
  stage.add_input("--smoothed", files.smoothed, "Smoothed map (xparam.smoothed/1), provenance only",
                  false);
  stage.add_input("--metrics", files.metrics, "Metrics (xparam.metrics/1)", false);
  stage.add_input("--ground-truth-errors", files.ground_truth_errors,
                  "Text file, one error value per source vertex ('nan' for none): heat map", false);
  stage.add_input("--timings-dir", files.timings_dir,
                  "Folder of per-stage wall times, <stage>.txt ('#' comments, then seconds), as "
                  "Makefile.pipeline writes into OUT/.timings; shown in the stages table (a "
                  "missing folder or file shows a dash)",
                  false);
  stage.add_output("--export-obj", files.export_obj,
                   "Write the source as a textured OBJ here (+ .mtl and .png of the same stem); "
                   "needs --embedding and --partmap",
                   false);
  stage.add_output("--export-target-obj", files.export_target_obj,
                   "Write the target with its atlas coordinates as a textured OBJ here", false);
  stage.add_param("--repeat", o.repeat, "Checker cells along the target's bounding-box diagonal");
  stage.add_param("--checker", o.checker,
                  "coded (dark cells tinted by position along the target's longest axis) or "
                  "classic (two-tone)");
  stage.add_param("--views", o.views,
                  "Comma-separated views: front, back, side, left, top, "
                  "bottom, iso");
  stage.add_param("--panel-width", o.panel_width, "Pixels of one mesh panel");
  stage.add_param("--panel-height", o.panel_height, "Pixels of one mesh panel");
  stage.add_param("--disk-panel", o.disk_panel, "Pixels of one (square) disk panel");
  stage.add_param("--supersample", o.supersample, "Antialiasing samples per pixel (1..4)");
  stage.add_param("--texture-size", o.texture_size, "Width of the baked atlas texture, pixels");
  stage.add_param("--preview-subdivision", o.preview_subdivision,
                  "Sub-triangles per face edge for the textured preview");

  return stage.run(argc, argv, [&] { run_report(o, files); });
}
