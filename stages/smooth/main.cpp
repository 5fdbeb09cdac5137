// xparam-smooth: stitches the relaxed part maps into one continuous map (thesis §3.5).
#include <future>

#include "common/cli.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/sha256.h"
#include "smooth.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp stage("xparam-smooth",
                 "Part-boundary smoothing: blends the two images of every overlap vertex, fills "
                 "vertices without an image and relaxes the bands (least-squares mesh with "
                 "mean-value weights pulled toward the hints).");
  std::string parts_path, partmap_path, src_path, tgt_path, out_path;
  SmoothOptions opt;
  stage.add_input("--parts", parts_path, "parts.json from xparam-segment");
  stage.add_input("--partmap", partmap_path, "relaxed.json from xparam-relax");
  stage.add_input("--source-mesh", src_path, "source mesh");
  stage.add_input("--target-mesh", tgt_path, "target mesh");
  stage.add_output("--out", out_path, "smoothed.json (schema xparam.smoothed/1)");
  stage.add_param("--hint-weight", opt.hint_weight, "w_h: pull toward the hint positions (eq. 3.20)");
  stage.add_param("--grow-rings", opt.grow_rings,
                  "rings of single-image vertices solved around each band");
  return stage.run(argc, argv, [&] {
    if (!(opt.hint_weight > 0)) throw UsageError("--hint-weight must be positive");
    if (opt.grow_rings < 0) throw UsageError("--grow-rings must be >= 0");
    // The inputs are read at once; each get() reports its error where the read was.
    auto source_future = std::async(std::launch::async, [&] { return load_mesh(src_path); });
    auto target_future = std::async(std::launch::async, [&] { return load_mesh(tgt_path); });
    auto parts_future = std::async(std::launch::async, [&] {
      return read_json_document(parts_path, "parts", kPartsSchemaMajor);
    });
    auto partmap_future = std::async(std::launch::async, [&] {
      return read_json_document(partmap_path, "partmap", kPartMapSchemaMajor);
    });
    LoadedMesh S = source_future.get(), T = target_future.get();
    json parts_doc = parts_future.get();
    require_made_from(parts_doc, parts_path, "source_mesh", src_path, S.sha256);
    require_made_from(parts_doc, parts_path, "target_mesh", tgt_path, T.sha256);
    Segmentation seg = parse_fields(parts_path, [&] { return segmentation_from_json(parts_doc, parts_path); });
    if (seg.source_vertices != S.mesh.num_vertices() || seg.target_vertices != T.mesh.num_vertices())
      throw InvalidInputError(parts_path, "was made for meshes of other sizes than " + src_path +
                                              " and " + tgt_path);
    json pm_doc = partmap_future.get();
    require_made_from(pm_doc, partmap_path, "parts", parts_path, sha256_file(parts_path));
    PartMapSet maps = parse_fields(partmap_path, [&] { return partmap_from_json(pm_doc, partmap_path); });
    if (maps.parts.size() != seg.parts.size() || maps.source_vertices != S.mesh.num_vertices())
      throw InvalidInputError(partmap_path, "does not belong to " + parts_path +
                                                " (part or vertex counts differ)");
    SmoothedPositions out = run_smooth(opt, S.mesh, T.mesh, seg, maps);
    json doc = smoothed_to_json(out);
    Provenance prov("xparam-smooth", smooth_options_to_json(opt));
    prov.add_input("parts", parts_path);
    prov.add_input("partmap", partmap_path);
    prov.add_input("source_mesh", src_path, S.sha256);
    prov.add_input("target_mesh", tgt_path, T.sha256);
    if (S.report.changed()) prov.add_repair("source_mesh", S.report.to_json());
    if (T.report.changed()) prov.add_repair("target_mesh", T.report.to_json());
    doc["provenance"] = prov.to_json();
    write_json_document(out_path, doc);
  });
}
