// xparam-relax: relaxation of the source part disks against the target disks (thesis §3.4.2).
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
#include "common/partmap_io.h"
#include "common/parts.h"
#include "common/sha256.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "stages/relax/relax.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp app("xparam-relax",
               "Relaxes the part disks of every part pair against each other (source and, by "
               "default, target) by iterative reweighting with the mapping error (skeleton "
               "distance) and the stretch error (schema xparam.partmap/1): for every source "
               "vertex of a part, its relaxed disk position and its image on the target (face "
               "and barycentric coordinates).");
  std::string emb_path, parts_path, ssk_path, tsk_path, match_path, source_path, target_path,
      out_path;
  RelaxOptions o;
  app.add_input("--embedding", emb_path, "Disk embeddings (embed.json, xparam.embedding/1)");
  app.add_input("--parts", parts_path, "Segmentation the embedding was made from (parts.json)");
  app.add_input("--source-skel", ssk_path, "Source skeleton (xparam.skeleton/1)");
  app.add_input("--target-skel", tsk_path, "Target skeleton (xparam.skeleton/1)");
  app.add_input("--match", match_path, "Skeleton correspondence (xparam.match/1)");
  app.add_input("--source-mesh", source_path, "Source mesh");
  app.add_input("--target-mesh", target_path, "Target mesh");
  app.add_output("--out", out_path, "Part maps (relaxed.json, xparam.partmap/1)");
  app.add_param("--mapping-weight", o.mapping_weight, "w_m: weight of the mapping error (eq. 3.8)");
  app.add_param("--stretch-weight", o.stretch_weight, "w_s: weight of the stretch error (eq. 3.8)");
  app.add_param("--step", o.step,
                "Exponent of the reweighting factor (1: eq. 3.8 as printed, which oscillates)");
  app.add_flag_param("--relax-target,!--no-relax-target", o.relax_target,
                     "Relax the target disk too, symmetrically (the default; "
                     "--no-relax-target keeps it as embedded)");
  app.add_param("--max-iterations", o.max_iterations, "Iteration cap per part");
  app.add_param("--displacement-tolerance", o.displacement_tolerance,
                "Converged when the largest vertex move of an iteration is below this (unit "
                "disk) and ...");
  app.add_param("--energy-tolerance", o.energy_tolerance,
                "... the relative energy change is below this");
  app.add_param("--patience", o.patience,
                "Stop when the energy has not improved for this many iterations (the "
                "lowest-energy state is written)");
  app.add_param("--weight-floor", o.weight_floor,
                "Smallest weight kept, as a fraction of the largest weight of its row");
  app.add_param("--solver", o.solver,
                "Linear solver: gmres-ldu (default), ldu, lu, gmres-lu, bicgstab-lu or gmres-ldlt");
  app.add_param("--threads", o.threads, "Worker threads over the part pairs");

  return app.run(argc, argv, [&] {
    if (!(o.mapping_weight >= 0) || !(o.stretch_weight >= 0) ||
        !(o.mapping_weight + o.stretch_weight > 0))
      throw UsageError("--mapping-weight and --stretch-weight must be >= 0, not both 0");
    if (o.max_iterations < 0) throw UsageError("--max-iterations must be >= 0");
    if (!(o.step > 0) || !(o.step <= 1)) throw UsageError("--step must be in (0, 1]");
    if (o.patience < 1) throw UsageError("--patience must be >= 1");
    if (!(o.weight_floor > 0) || !(o.weight_floor < 1))
      throw UsageError("--weight-floor must be in (0, 1)");
    if (o.threads < 1) throw UsageError("--threads must be >= 1");
    disk_solver_kind_from_string(o.solver);

    // Reading is independent per file: on o.threads threads, in this order (the error of the
    // first failing step in this order is the one reported, as if run one after the other).
    Stopwatch clock;
    LoadedMesh S, T;
    json parts_doc, emb_doc, ssk_doc, tsk_doc, match_doc;
    std::string parts_sha, ssk_sha, tsk_sha, match_sha;
    const std::vector<std::function<void()>> reads = {
        [&] { S = load_mesh(source_path, MeshLoadOptions()); },
        [&] { T = load_mesh(target_path, MeshLoadOptions()); },
        [&] { parts_sha = sha256_file(parts_path); },
        [&] { parts_doc = read_json_document(parts_path, "parts", kPartsSchemaMajor); },
        [&] { emb_doc = read_json_document(emb_path, "embedding", kEmbeddingSchemaMajor); },
        [&] { ssk_doc = read_json_document(ssk_path, "skeleton", kSkeletonSchemaMajor); },
        [&] { tsk_doc = read_json_document(tsk_path, "skeleton", kSkeletonSchemaMajor); },
        [&] { match_doc = read_json_document(match_path, "match", kMatchSchemaMajor); },
        [&] { ssk_sha = sha256_file(ssk_path); },
        [&] { tsk_sha = sha256_file(tsk_path); },
        [&] { match_sha = sha256_file(match_path); },
    };
    parallel_invoke(reads, o.threads);
    const double t_read = clock.seconds();
    require_made_from(parts_doc, parts_path, "source_mesh", source_path, S.sha256);
    require_made_from(parts_doc, parts_path, "target_mesh", target_path, T.sha256);
    require_made_from(parts_doc, parts_path, "source_skeleton", ssk_path, ssk_sha);
    require_made_from(parts_doc, parts_path, "target_skeleton", tsk_path, tsk_sha);
    require_made_from(parts_doc, parts_path, "match", match_path, match_sha);
    require_made_from(emb_doc, emb_path, "parts", parts_path, parts_sha);
    require_made_from(emb_doc, emb_path, "source_mesh", source_path, S.sha256);
    require_made_from(emb_doc, emb_path, "target_mesh", target_path, T.sha256);
    require_made_from(ssk_doc, ssk_path, "mesh", source_path, S.sha256);
    require_made_from(tsk_doc, tsk_path, "mesh", target_path, T.sha256);
    require_made_from(match_doc, match_path, "source_skeleton", ssk_path, ssk_sha);
    require_made_from(match_doc, match_path, "target_skeleton", tsk_path, tsk_sha);

    Segmentation seg;
    Embedding emb;
    Skeleton ssk, tsk;
    const std::vector<std::function<void()>> parses = {
        [&] {
          seg = parse_fields(parts_path,
                             [&] { return segmentation_from_json(parts_doc, parts_path); });
        },
        [&] { emb = embedding_from_json(emb_doc, emb_path); },
        [&] {
          ssk = parse_fields(ssk_path, [&] { return skeleton_from_json(ssk_doc, ssk_path); });
        },
        [&] {
          tsk = parse_fields(tsk_path, [&] { return skeleton_from_json(tsk_doc, tsk_path); });
        },
    };
    parallel_invoke(parses, o.threads);
    SkeletonMatch match = parse_fields(
        match_path, [&] { return skeleton_match_from_json(match_doc, match_path, ssk, tsk); });

    RelaxFiles files{parts_path, emb_path, ssk_path, tsk_path, match_path};
    const double t_parse = clock.seconds();
    PartMapSet maps = run_relax(o, seg, emb, S.mesh, T.mesh, ssk, tsk, match, files);
    const double t_relax = clock.seconds();

    Provenance prov("xparam-relax", json(o));
    prov.add_input("embedding", emb_path);
    prov.add_input("parts", parts_path, parts_sha);
    prov.add_input("source_skeleton", ssk_path, ssk_sha);
    prov.add_input("target_skeleton", tsk_path, tsk_sha);
    prov.add_input("match", match_path, match_sha);
    prov.add_input("source_mesh", source_path, S.sha256);
    prov.add_input("target_mesh", target_path, T.sha256);
    prov.add_repair("source_mesh", S.report.to_json());
    prov.add_repair("target_mesh", T.report.to_json());
    json out = partmap_to_json(maps);
    out["provenance"] = prov.to_json();
    write_json_document(out_path, out);
    log_info("wrote " + out_path + " (" + std::to_string(maps.parts.size()) + " part maps)");
    log_phase_times(t_read, t_parse, t_relax, clock.seconds(), "relaxation");
  });
}
