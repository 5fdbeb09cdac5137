// xparam-embed: initial disk embedding of every part pair (thesis §3.4.1).
#include <functional>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/disk_embedding.h"
#include "common/embedding_io.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/parallel_for.h"
#include "common/parts.h"
#include "stages/embed/embed.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp app("xparam-embed",
               "Embeds both sides of every part pair on the unit disk (schema "
               "xparam.embedding/1): closed boundary loops filled by a fan over a temporary "
               "vertex, Floater mean-value weights, the open loop on the circle by arc length "
               "with the matching points at the same angles on both sides, then a few "
               "Yoshizawa-Belyaev-Seidel stretch iterations.");
  std::string parts_path, source_path, target_path, out_path;
  EmbedOptions o;
  app.add_input("--parts", parts_path, "Segmentation (parts.json, schema xparam.parts/1)");
  app.add_input("--source-mesh", source_path, "Source mesh the parts were made for");
  app.add_input("--target-mesh", target_path, "Target mesh the parts were made for");
  app.add_output("--out", out_path, "Embedding document (embed.json)");
  app.add_param("--stretch-iterations", o.stretch_iterations,
                "Maximum YBS stretch iterations per disk (0: plain mean-value embedding)");
  app.add_param("--stretch-min-decrease", o.stretch_min_decrease,
                "Stop the stretch iterations after one that lowers the L2 stretch by less than "
                "this fraction (one that does not lower it is undone)");
  app.add_param("--solver", o.solver,
                "Linear solver: ldu (default), gmres-ldu, lu, gmres-lu, bicgstab-lu or gmres-ldlt");
  app.add_flag_param("--twist-search,!--no-twist-search", o.twist_search,
                     "Turn each target disk (one automatic matching point) by the rotation that "
                     "least distorts the part's composite map");
  app.add_param("--twist-max-angle", o.twist.max_angle,
                "Largest target-disk rotation tried either way, degrees");
  app.add_param("--twist-step", o.twist.step, "Coarse step of the rotation scan, degrees");
  app.add_param("--twist-min-gain", o.twist.min_gain,
                "Apply a rotation only if it lowers the composite distortion by this fraction");
  app.add_flag_param("--twist-interior-only,!--twist-allow-edge", o.twist.interior_only,
                     "Apply a rotation only if the energy minimum lies inside the range");
  app.add_param("--twist-energy-cap", o.twist.energy_cap,
                "Per-triangle cap of the symmetric Dirichlet energy in the twist search (> 4)");
  app.add_param("--threads", o.threads, "Worker threads over the part sides");

  return app.run(argc, argv, [&] {
    if (o.stretch_iterations < 0) throw UsageError("--stretch-iterations must be >= 0");
    if (!(o.stretch_min_decrease >= 0)) throw UsageError("--stretch-min-decrease must be >= 0");
    if (o.threads < 1) throw UsageError("--threads must be >= 1");
    if (!(o.twist.max_angle >= 0 && o.twist.max_angle <= 180))
      throw UsageError("--twist-max-angle must be in [0, 180]");
    if (!(o.twist.step > 0)) throw UsageError("--twist-step must be > 0");
    if (!(o.twist.min_gain >= 0)) throw UsageError("--twist-min-gain must be >= 0");
    if (!(o.twist.energy_cap > 4)) throw UsageError("--twist-energy-cap must be > 4");
    disk_solver_kind_from_string(o.solver);
    // The three reads are independent: on o.threads threads; the error of the first failing
    // one in this order is reported (as if run one after the other).
    Stopwatch clock;
    json doc;
    LoadedMesh S, T;
    const std::vector<std::function<void()>> reads = {
        [&] { doc = read_json_document(parts_path, "parts", kPartsSchemaMajor); },
        [&] { S = load_mesh(source_path, MeshLoadOptions()); },
        [&] { T = load_mesh(target_path, MeshLoadOptions()); },
    };
    parallel_invoke(reads, o.threads);
    const double t_read = clock.seconds();
    require_made_from(doc, parts_path, "source_mesh", source_path, S.sha256);
    require_made_from(doc, parts_path, "target_mesh", target_path, T.sha256);
    Segmentation seg =
        parse_fields(parts_path, [&] { return segmentation_from_json(doc, parts_path); });
    const double t_parse = clock.seconds();
    Embedding emb = run_embed(o, seg, S.mesh, T.mesh, parts_path);
    const double t_embed = clock.seconds();
    Provenance prov("xparam-embed", json(o));
    prov.add_input("parts", parts_path);
    prov.add_input("source_mesh", source_path, S.sha256);
    prov.add_input("target_mesh", target_path, T.sha256);
    prov.add_repair("source_mesh", S.report.to_json());
    prov.add_repair("target_mesh", T.report.to_json());
    json out = embedding_to_json(emb);
    out["provenance"] = prov.to_json();
    write_json_document(out_path, out);
    log_info("wrote " + out_path + " (" + std::to_string(emb.parts.size()) + " part pairs)");
    log_phase_times(t_read, t_parse, t_embed, clock.seconds(), "embedding");
  });
}
