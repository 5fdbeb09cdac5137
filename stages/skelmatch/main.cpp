// xparam-skelmatch: skeleton-to-skeleton correspondence (schema xparam.match/1).
#include <fstream>
#include <future>
#include <sstream>

#include "common/cli.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/sha256.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "stages/skelmatch/skelmatch.h"

using namespace xparam;

namespace {

struct LoadedSkeleton {
  json doc;
  Skeleton skeleton;
};

LoadedSkeleton load_skeleton(const std::string& path) {
  LoadedSkeleton s;
  s.doc = read_json_document(path, "skeleton", kSkeletonSchemaMajor);
  s.skeleton = skeleton_from_json(s.doc, path);
  validate_skeleton_for_matching(s.skeleton, path);
  return s;
}

// Checks that `skel` (read from skel_path) was computed on the mesh at mesh_path.
void check_mesh(const LoadedSkeleton& skel, const std::string& skel_path,
                const std::string& mesh_path, const LoadedMesh& lm, const std::string& role,
                Provenance& prov) {
  const std::string sha = lm.sha256.empty() ? sha256_file(mesh_path) : lm.sha256;
  require_made_from(skel.doc, skel_path, "mesh", mesh_path, sha);
  if (lm.mesh.num_vertices() != skel.skeleton.mesh_vertices)
    throw InvalidInputError(
        skel_path, "was made from a mesh with " + std::to_string(skel.skeleton.mesh_vertices) +
                       " vertices, but " + mesh_path + " has " +
                       std::to_string(lm.mesh.num_vertices()) + " (after repair)");
  prov.add_input(role, mesh_path, sha);
  if (lm.report.changed()) prov.add_repair(role, lm.report.to_json());
}

ManualPairs load_manual(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInputError(path, "cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  json doc;
  try {
    doc = json::parse(ss.str());
  } catch (const json::parse_error& e) {
    throw InvalidInputError(path, "not valid JSON (byte " + std::to_string(e.byte) + ")");
  }
  return manual_pairs_from_json(doc, path);
}

}  // namespace

int main(int argc, char** argv) {
  StageApp app("xparam-skelmatch",
               "Matches the terminal and junction nodes of two curve skeletons and maps every "
               "node of each onto the other (thesis §3.2). Output: xparam.match/1.");
  std::string source_path, target_path, source_mesh, target_mesh, manual_path, out_path;
  app.add_input("--source", source_path, "Source skeleton (xparam.skeleton/1)");
  app.add_input("--target", target_path, "Target skeleton (xparam.skeleton/1)");
  app.add_input("--source-mesh", source_mesh,
                "Source mesh the skeleton was made from (checked: SHA-256, vertex count)", false);
  app.add_input("--target-mesh", target_mesh,
                "Target mesh the skeleton was made from (checked: SHA-256, vertex count)", false);
  app.add_input("--manual", manual_path,
                "Manual pairs: {\"pairs\": [{\"source\": id | \"source_point\": [x,y,z], "
                "\"target\": id | \"target_point\": [x,y,z]}], \"auto_complete\": true}",
                false);
  app.add_output("--out", out_path, "Output match (xparam.match/1)");
  SkelmatchOptions opt;
  app.add_param("--sigma-geodesic", opt.sigma_geodesic,
                "Tolerance of feature-to-feature skeleton geodesics (units of D)");
  app.add_param("--sigma-geodesic-relative", opt.sigma_geodesic_relative,
                "... plus this fraction of the longer distance (proportions differ)");
  app.add_param("--sigma-eccentricity", opt.sigma_eccentricity,
                "Tolerance of a terminal's mean geodesic distance (units of D)");
  app.add_param("--sigma-length", opt.sigma_length, "Tolerance of limb and branch lengths (D)");
  app.add_param("--spur-extent", opt.spur_extent,
                "Limbs pass junctions whose side subtrees (toes, fingers) are shorter than this "
                "* D or --spur-ratio * the distance walked ...");
  app.add_param("--spur-share", opt.spur_share,
                "... and lighter than this share of all vertices or --spur-ratio * the weight of "
                "the part walked");
  app.add_param("--spur-ratio", opt.spur_ratio, "See --spur-extent and --spur-share");
  app.add_param("--sigma-radius", opt.sigma_radius,
                "Tolerance of log(limb radius / median radius)");
  app.add_param("--sigma-share-base", opt.sigma_share_base,
                "Tolerance of branch vertex shares: constant part");
  app.add_param("--sigma-share-relative", opt.sigma_share_relative,
                "Tolerance of branch vertex shares: part proportional to the share");
  app.add_param("--symmetry-weight", opt.symmetry_weight,
                "Cost of a relation contradicting the symmetric pairs (arms map to arms, not to "
                "an arm and the head); 0 disables it");
  app.add_param("--symmetry-temperature", opt.symmetry_temperature,
                "Symmetric-pair score: exp(-residual / this)");
  app.add_param("--symmetry-tolerance", opt.symmetry_tolerance,
                "Symmetric pairs: relative tolerance of their distances to the other terminals");
  app.add_param("--symmetry-angle", opt.symmetry_angle,
                "Symmetric pairs: tolerance of their angles with the body axis (radians)");
  app.add_param("--symmetry-low", opt.symmetry_low,
                "Symmetric pairs: mutually best pairs scoring this count 0 ...");
  app.add_param("--symmetry-high", opt.symmetry_high, "... and this or more count fully");
  app.add_param("--orientation-weight", opt.orientation_weight,
                "Weight of the left/right (triple product) term; 0 disables it");
  app.add_param("--orientation-conditioning", opt.orientation_conditioning,
                "|normalised triple product| at which a flipped triple costs fully");
  app.add_param("--unmatched-base", opt.unmatched_base, "Cost of an unmatched terminal: base");
  app.add_param("--unmatched-length", opt.unmatched_length,
                "Cost of an unmatched terminal: per branch length / D");
  app.add_param("--unmatched-share", opt.unmatched_share,
                "Cost of an unmatched terminal: per branch vertex share");
  app.add_param("--candidates-per-terminal", opt.candidates_per_terminal,
                "Search: target candidates per source terminal");
  app.add_param("--max-terminals", opt.max_terminals,
                "Search: terminals per skeleton taking part (most important first)");
  app.add_param("--electors", opt.electors, "Voting: number of best candidates that vote");
  app.add_param("--elector-window", opt.elector_window,
                "Voting: electors cost at most this much more than the best");
  app.add_param("--vote-temperature", opt.vote_temperature,
                "Voting: elector weight exp(-(cost - best) / temperature)");
  app.add_param("--search-budget", opt.search_budget, "Search: expansion budget");
  app.add_param("--length-smoothing", opt.length_smoothing,
                "Smoothing passes of branch polylines before measuring lengths");

  return app.run(argc, argv, [&]() {
    if (opt.sigma_geodesic <= 0 || opt.sigma_eccentricity <= 0 || opt.sigma_length <= 0 ||
        opt.sigma_radius <= 0 || opt.sigma_share_base <= 0 || opt.sigma_share_relative < 0 ||
        opt.orientation_conditioning <= 0 || opt.vote_temperature <= 0 ||
        opt.symmetry_temperature <= 0 || opt.symmetry_tolerance <= 0 || opt.symmetry_angle <= 0)
      throw UsageError(
          "the sigma, tolerance, conditioning and temperature parameters must be positive");
    if (!(opt.symmetry_high > opt.symmetry_low))
      throw UsageError("--symmetry-high must be greater than --symmetry-low");
    if (opt.spur_extent < 0 || opt.spur_ratio < 0 || opt.spur_share < 0)
      throw UsageError("--spur-extent, --spur-share and --spur-ratio must not be negative");
    if (opt.sigma_geodesic_relative < 0)
      throw UsageError("--sigma-geodesic-relative must not be negative");
    if (opt.orientation_weight < 0 || opt.symmetry_weight < 0 || opt.unmatched_base < 0 ||
        opt.unmatched_length < 0 || opt.unmatched_share < 0 || opt.elector_window < 0)
      throw UsageError("weights, unmatched costs and the elector window must not be negative");
    if (opt.length_smoothing < 0) throw UsageError("--length-smoothing must not be negative");
    if (opt.candidates_per_terminal < 1 || opt.max_terminals < 1 || opt.electors < 1 ||
        opt.search_budget < 1)
      throw UsageError(
          "--candidates-per-terminal, --max-terminals, --electors and "
          "--search-budget must be at least 1");

    Provenance prov("xparam-skelmatch", json(opt));
    // The inputs are read at once; each get() reports its error where the read was.
    auto source_future = std::async(std::launch::async, [&] { return load_skeleton(source_path); });
    auto target_future = std::async(std::launch::async, [&] { return load_skeleton(target_path); });
    auto mesh_future = [](const std::string& path) {
      return std::async(std::launch::async, [path] {
        return path.empty() ? LoadedMesh() : load_mesh(path, MeshLoadOptions());
      });
    };
    auto source_mesh_future = mesh_future(source_mesh);
    auto target_mesh_future = mesh_future(target_mesh);
    LoadedSkeleton src = source_future.get();
    LoadedSkeleton tgt = target_future.get();
    prov.add_input("source_skeleton", source_path);
    prov.add_input("target_skeleton", target_path);
    const LoadedMesh source_loaded = source_mesh_future.get();
    if (!source_mesh.empty())
      check_mesh(src, source_path, source_mesh, source_loaded, "source_mesh", prov);
    const LoadedMesh target_loaded = target_mesh_future.get();
    if (!target_mesh.empty())
      check_mesh(tgt, target_path, target_mesh, target_loaded, "target_mesh", prov);
    ManualPairs manual;
    if (!manual_path.empty()) {
      manual = load_manual(manual_path);
      prov.add_input("manual", manual_path);
    }

    Stopwatch watch;
    SkeletonMatch match =
        run_skelmatch(opt, src.skeleton, tgt.skeleton, manual_path.empty() ? nullptr : &manual);
    const double seconds = watch.seconds();

    std::ostringstream msg;
    msg << match.pairs.size() << " pairs (";
    int nt = 0, nj = 0, nm = 0;
    for (const auto& p : match.pairs) {
      if (p.origin == "manual")
        ++nm;
      else if (p.kind == "terminal")
        ++nt;
      else
        ++nj;
    }
    msg << nt << " terminal, " << nj << " junction, " << nm << " manual), "
        << match.unmatched_source.size() << " unmatched source / " << match.unmatched_target.size()
        << " unmatched target features, cost " << match.score.value("total", 0.0) << ", "
        << static_cast<int>(seconds * 1000 + 0.5) << " ms";
    log_info(msg.str());
    for (const auto& p : match.pairs)
      log_verbose("  source " + std::to_string(p.source) + " -> target " +
                  std::to_string(p.target) + " (" + p.kind + ", " + p.origin + ", confidence " +
                  std::to_string(p.confidence) + ")");

    json doc = skeleton_match_to_json(match);
    doc["provenance"] = prov.to_json();
    write_json_document(out_path, doc);
  });
}
