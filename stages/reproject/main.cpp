// xparam-reproject: projects the smoothed source vertices onto the target surface and writes
// the final map (map.json) and the source connectivity at the mapped positions (PLY).
#include <future>

#include "common/cli.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/smoothed_io.h"
#include "reproject.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp stage("xparam-reproject",
                 "Re-projection: every smoothed source vertex to the closest point of the target "
                 "surface (AABB tree); writes the final map.");
  std::string smoothed_path, src_path, tgt_path, out_path, ply_path;
  ReprojectOptions opt;
  stage.add_input("--smoothed", smoothed_path, "smoothed.json from xparam-smooth");
  stage.add_input("--target-mesh", tgt_path, "target mesh");
  stage.add_input("--source-mesh", src_path,
                  "source mesh (its faces drive the untangling and --ply)");
  stage.add_output("--out", out_path, "map.json (schema xparam.map/1)");
  stage.add_output("--ply", ply_path, "source connectivity at the mapped positions (PLY)", false);
  stage.add_param("--threads", opt.threads, "threads for the queries (0: all cores)");
  stage.add_param("--untangle-rounds", opt.untangle.max_rounds,
                  "rounds of local smoothing around flipped image triangles (0: off)");
  stage.add_param("--untangle-rings", opt.untangle.rings,
                  "rings of vertices around the flipped faces smoothed in the first round");
  stage.add_param("--untangle-grow-every", opt.untangle.grow_every,
                  "the ring count grows by one every this many rounds");
  stage.add_param("--untangle-max-rings", opt.untangle.max_rings, "largest ring count");
  stage.add_param("--untangle-passes", opt.untangle.passes, "smoothing passes per round");
  stage.add_param("--untangle-search-rings", opt.untangle.search_rings,
                  "target-face rings searched for a relocated vertex's new image");
  stage.add_param("--untangle-max-search-rings", opt.untangle.max_search_rings,
                  "... more where a vertex's image edges span more target edges, up to this");
  stage.add_param(
      "--untangle-candidates", opt.untangle.max_candidates,
      "relocation candidates evaluated per vertex (nearest to the neighbours' average)");
  stage.add_param("--untangle-fine", opt.untangle.fine_candidates,
                  "also relocate by short moves toward the neighbours' images");
  stage.add_param("--untangle-budget", opt.untangle.query_budget,
                  "flip tests per source vertex the untangling may spend in total");
  stage.add_param("--untangle-repeats", opt.untangle.repeats,
                  "untangling passes at most, each from the last one's result, while flips drop");
  stage.add_param("--untangle-repeat-max-fraction", opt.untangle.repeat_max_fraction,
                  "repeat only when at most this fraction of triangles is still flipped");
  stage.add_param(
      "--joint-candidates", opt.untangle.joint_candidates,
      "last step: candidates per corner when two corners of a flipped triangle move together");
  stage.add_param("--joint-triple-candidates", opt.untangle.joint_triple_candidates,
                  "... per corner when all three move");
  stage.add_param("--joint-plateau-rounds", opt.untangle.joint_plateau_rounds,
                  "... rounds of moving the corners' neighbours between joint searches");
  stage.add_param("--joint-sweeps", opt.untangle.joint_sweeps,
                  "... sweeps over the flipped triangles (0: off)");
  stage.add_param("--joint-max-faces", opt.untangle.joint_max_faces,
                  "... skipped when more triangles than this are flipped");
  stage.add_param("--untangle-patience", opt.untangle.patience,
                  "stop after this many rounds without a new lowest flip count");
  stage.add_param("--chart-attempts", opt.untangle.chart.attempts,
                  "chart untangling attempts (0: off), each with larger clusters");
  stage.add_param("--chart-rings", opt.untangle.chart.rings,
                  "source rings around flipped faces freed in the first chart attempt");
  stage.add_param("--chart-ring-step", opt.untangle.chart.ring_step,
                  "rings added per chart attempt");
  stage.add_param("--chart-target-rings", opt.untangle.chart.target_rings,
                  "target-face rings around the images that make a chart");
  stage.add_param("--chart-kernel-passes", opt.untangle.chart.kernel_passes,
                  "Gauss-Seidel kernel-projection passes per chart");
  stage.add_param("--chart-margin", opt.untangle.chart.margin,
                  "kernel shrink: least new triangle height / link edge");
  stage.add_param("--chart-tutte-sweeps", opt.untangle.chart.tutte_sweeps,
                  "Gauss-Seidel sweeps of a chart's Tutte re-solve");
  stage.add_param("--chart-budget", opt.untangle.chart.work_budget,
                  "chart work budget (kernel computations per vertex of the larger mesh)");
  stage.add_param("--chart-max-move", opt.untangle.chart.max_move,
                  "reject a chart that moves an image further (mean target edges)");
  stage.add_param("--chart-optimise", opt.untangle.chart.optimise,
                  "untangle stuck charts by foldover-free energy minimisation");
  stage.add_param("--chart-optimise-max-inverted", opt.untangle.chart.optimise_max_inverted,
                  "... only when at most this many chart triangles are inverted");
  stage.add_param("--chart-optimise-budget", opt.untangle.chart.optimise_budget,
                  "... at most this many triangle evaluations per vertex in total");
  stage.add_param("--chart-max-cluster", opt.untangle.chart.max_cluster_vertices,
                  "clusters with more free vertices are left to the rounds");
  stage.add_param("--refine-iterations", opt.refine.iterations,
                  "as-rigid-as-possible relaxation on the target: iterations (0: off)");
  stage.add_param(
      "--refine-surface-weight", opt.refine.surface_weight,
      "... weight of the pull toward the current images along the surface (in every direction "
      "with --refine-normal-weight 0)");
  stage.add_param("--refine-normal-weight", opt.refine.normal_weight,
                  "... if > 0: weight of the pull across the surface (the other only along it)");
  stage.add_param("--refine-cg-iterations", opt.refine.cg_iterations,
                  "... conjugate-gradient iterations per solve with --refine-normal-weight");
  stage.add_param("--refine-max-bad-fraction", opt.refine.max_bad_fraction,
                  "... skipped when more of the untangled map's triangles are flipped");
  stage.add_param("--refine-anderson", opt.refine.anderson,
                  "... Anderson acceleration: earlier iterations mixed in (0: off)");
  stage.add_param("--refine-half-steps", opt.refine.half_steps,
                  "... halve a move that turns a triangle bad before undoing it");
  stage.add_param("--refine-max-step", opt.refine.max_step,
                  "... largest move of an image per iteration (mean target edges)");
  return stage.run(argc, argv, [&] {
    Stopwatch clock;
    // The three inputs are read at once; each get() reports its error where the read was.
    auto target_future = std::async(std::launch::async, [&] { return load_mesh(tgt_path); });
    auto smoothed_future = std::async(std::launch::async, [&] {
      return read_json_document(smoothed_path, "smoothed", kSmoothedSchemaMajor);
    });
    auto source_future = std::async(std::launch::async, [&] { return load_mesh(src_path); });
    LoadedMesh T = target_future.get();
    json sdoc = smoothed_future.get();
    require_made_from(sdoc, smoothed_path, "target_mesh", tgt_path, T.sha256);
    SmoothedPositions sm = smoothed_from_json(sdoc, smoothed_path);
    if (sm.target_vertices != T.mesh.num_vertices() || sm.target_faces != T.mesh.num_faces())
      throw InvalidInputError(smoothed_path,
                              "was made for a target of another size than " + tgt_path);
    LoadedMesh S = source_future.get();
    require_made_from(sdoc, smoothed_path, "source_mesh", src_path, S.sha256);
    if (S.mesh.num_vertices() != sm.source_vertices)
      throw InvalidInputError(smoothed_path, "has " + std::to_string(sm.source_vertices) +
                                                 " vertices but " + src_path + " has " +
                                                 std::to_string(S.mesh.num_vertices()));
    const double t_read = clock.seconds();
    ReprojectResult r = run_reproject(opt, S.mesh, T.mesh, sm.position);
    const double t_work = clock.seconds();
    auto ms = [](double x) { return std::to_string(static_cast<int>(1000 * x + 0.5)) + " ms"; };
    log_verbose("reproject: steps: tree " + ms(r.seconds.tree) + ", projection " +
                ms(r.seconds.projection) + ", untangling " + ms(r.seconds.untangle) +
                ", refinement " + ms(r.seconds.refine) + ", joint relocation " +
                ms(r.seconds.joint));
    log_info("reproject: " + std::to_string(r.map.size()) + " vertices, mean distance moved " +
             std::to_string(r.mean_distance) + ", max " + std::to_string(r.max_distance));
    if (r.refine.skipped)
      log_info("reproject: refinement skipped: " + std::to_string(r.refine.bad_before) +
               " flipped or collapsed image triangles, more than --refine-max-bad-fraction");
    else if (r.refine.iterations > 0)
      log_info("reproject: refinement: " + std::to_string(r.refine.iterations) +
               " iterations, ARAP energy " + std::to_string(r.refine.energy_before) + " -> " +
               std::to_string(r.refine.energy_after) + ", images moved " +
               std::to_string(r.refine.mean_move) + " mean / " + std::to_string(r.refine.max_move) +
               " max target edges, " + std::to_string(r.refine.rejected_jumps) +
               " jumps not taken, " + std::to_string(r.refine.reverted) +
               " moves halved or undone; flipped " + std::to_string(r.refine.bad_before) + " -> " +
               std::to_string(r.refine.bad_after) + " (" + std::to_string(r.refine_flipped_exact) +
               " by the evaluation's test)");
    const ChartUntangleStats& ch = r.untangle.chart;
    log_info("reproject: chart untangling: " + std::to_string(ch.flipped_before) + " -> " +
             std::to_string(ch.flipped_after) + " flipped or zero-area image triangles, " +
             std::to_string(ch.accepted) + " of " + std::to_string(ch.clusters) +
             " cluster charts kept, " + std::to_string(ch.skipped_not_disk) + " not disks, " +
             std::to_string(ch.stuck_in_chart) + " stuck in the chart, " +
             std::to_string(ch.worse_in_3d) + " not better on the surface, " +
             std::to_string(ch.moved_too_far) + " moving an image too far; " +
             std::to_string(ch.optimised_untangled) + " of " + std::to_string(ch.optimised) +
             " energy minimisations fold-free; work " + std::to_string(ch.work) +
             (ch.budget_exhausted ? ", budget spent" : ""));
    log_info("reproject: untangling: " + std::to_string(r.untangle.flipped_before) +
             " flipped image triangles -> " + std::to_string(r.untangle.flipped_after) + " in " +
             std::to_string(r.untangle.rounds) + " rounds, " +
             std::to_string(r.untangle.moved_vertices) + " vertices moved (" +
             std::to_string(r.untangle.relocated) + " relocations, " +
             std::to_string(r.untangle.passes) + " pass(es))" +
             (r.untangle.budget_exhausted ? ", work budget spent" : ""));
    if (r.joint.flipped_before > 0)
      log_info("reproject: joint relocation: " + std::to_string(r.joint.flipped_before) + " -> " +
               std::to_string(r.joint.flipped_after) + " flipped image triangles, " +
               std::to_string(r.joint.moves) + " vertex moves, " + std::to_string(r.joint.queries) +
               " queries");
    Provenance prov("xparam-reproject", json(opt));
    prov.add_input("smoothed", smoothed_path);
    prov.add_input("target_mesh", tgt_path, T.sha256);
    prov.add_input("source_mesh", src_path, S.sha256);
    prov.set_extra("projection", {{"mean_distance", r.mean_distance},
                                  {"max_distance", r.max_distance},
                                  {"flipped_before_untangle", r.untangle.flipped_before},
                                  {"flipped_after_untangle", r.untangle.flipped_after},
                                  {"chart_untangle",
                                   {{"flipped_before", ch.flipped_before},
                                    {"flipped_after", ch.flipped_after},
                                    {"clusters", ch.clusters},
                                    {"accepted", ch.accepted},
                                    {"not_disks", ch.skipped_not_disk},
                                    {"stuck", ch.stuck_in_chart},
                                    {"not_better", ch.worse_in_3d},
                                    {"too_far", ch.moved_too_far},
                                    {"optimised", ch.optimised},
                                    {"optimised_untangled", ch.optimised_untangled},
                                    {"moved_vertices", ch.moved_vertices}}},
                                  {"refinement",
                                   {{"iterations", r.refine.iterations},
                                    {"arap_energy_before", r.refine.energy_before},
                                    {"arap_energy_after", r.refine.energy_after},
                                    {"mean_move_edges", r.refine.mean_move},
                                    {"max_move_edges", r.refine.max_move},
                                    {"jumps_not_taken", r.refine.rejected_jumps},
                                    {"moves_undone", r.refine.reverted},
                                    {"anderson_rejected", r.refine.anderson_rejected}}},
                                  {"joint_relocation",
                                   {{"flipped_before", r.joint.flipped_before},
                                    {"flipped_after", r.joint.flipped_after},
                                    {"moves", r.joint.moves}}},
                                  {"untangle_rounds", r.untangle.rounds},
                                  {"untangle_passes", r.untangle.passes},
                                  {"untangle_moved_vertices", r.untangle.moved_vertices},
                                  {"untangle_relocations", r.untangle.relocated},
                                  {"untangle_budget_exhausted", r.untangle.budget_exhausted}});
    json doc = surface_map_to_json(r.map, T, prov.to_json());
    if (!ply_path.empty()) {
      Mesh on_target;
      on_target.F = S.mesh.F;
      on_target.V.resize(S.mesh.num_vertices(), 3);
      for (int i = 0; i < S.mesh.num_vertices(); ++i)
        on_target.V.row(i) = r.map.position[static_cast<size_t>(i)].transpose();
      write_mesh(ply_path, on_target);
    }
    write_json_document(out_path, doc);
    log_phase_times(t_read, t_read, t_work, clock.seconds(), "reprojection");
  });
}
