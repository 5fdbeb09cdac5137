// xparam-segment: consistent segmentation of the source and target meshes into disk-like part
// pairs with overlapping boundaries and matching points (thesis §3.3, §3.4.1).
#include <fstream>
#include <future>
#include <sstream>

#include "common/atomic_write.h"
#include "common/cli.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/mesh_io.h"
#include "common/parts.h"
#include "common/sha256.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"
#include "stages/segment/segment.h"

using namespace xparam;

namespace {

struct SkeletonInput {
  std::string path;
  std::string sha256;
  Skeleton skeleton;
};

// Reads a skeleton document and checks it was computed on `mesh` (provenance hash and vertex
// count).
SkeletonInput read_skeleton(const std::string& path, const LoadedMesh& mesh,
                            const std::string& mesh_flag) {
  SkeletonInput in;
  in.path = path;
  const json doc = read_json_document(path, "skeleton", kSkeletonSchemaMajor);
  in.sha256 = sha256_file(path);
  require_made_from(doc, path, "mesh", mesh.path, mesh.sha256);
  in.skeleton = parse_fields(path, [&] { return skeleton_from_json(doc, path); });
  if (in.skeleton.mesh_vertices != mesh.mesh.num_vertices())
    throw InvalidInputError(path, "was computed on a mesh with " +
                                      std::to_string(in.skeleton.mesh_vertices) +
                                      " vertices, but " + mesh_flag + " " + mesh.path + " has " +
                                      std::to_string(mesh.mesh.num_vertices()) + " (after repair)");
  return in;
}

}  // namespace

int main(int argc, char** argv) {
  StageApp stage("xparam-segment",
                 "Segments the source and target meshes into consistent part pairs (thesis "
                 "§3.3): small terminal skeleton paths are filtered, every main path is cut at its "
                 "centre, the cuts are transferred to the target skeleton through the skeleton "
                 "map, each part grows past its cuts into an overlap band, and each part's open "
                 "boundary loop gets matching points (automatic, or from --matching-points).");
  std::string source_mesh, target_mesh, source_skel, target_skel, match_path, mp_path, out_path;
  std::string source_ply, target_ply;
  SegmentOptions o;
  stage.add_input("--source-mesh", source_mesh, "Source mesh (.off .obj .ply .stl)");
  stage.add_input("--target-mesh", target_mesh, "Target mesh");
  stage.add_input("--source-skel", source_skel, "Skeleton of the source mesh (xparam.skeleton/1)");
  stage.add_input("--target-skel", target_skel, "Skeleton of the target mesh (xparam.skeleton/1)");
  stage.add_input("--match", match_path, "Skeleton correspondence (xparam.match/1)");
  stage.add_input("--matching-points", mp_path,
                  "User matching points: {\"points\": [{\"part\": k, \"source_vertex\": i | "
                  "\"source_point\": [x,y,z], \"target_vertex\": j | \"target_point\": [x,y,z]}]}; "
                  "each is snapped to the nearest vertex of the part's open loop and replaces the "
                  "part's automatic points",
                  false);
  stage.add_output("--out", out_path, "Segmentation (xparam.parts/1)");
  stage.add_output("--source-ply", source_ply,
                   "Source mesh coloured by part (PLY; overlap bands in a blend colour)", false);
  stage.add_output("--target-ply", target_ply, "Target mesh coloured by part (PLY)", false);
  stage
      .add_param("--min-terminal-length", o.min_terminal_length,
                 "Filter terminal skeleton paths shorter than this fraction of the skeleton "
                 "extent D")
      ->check(CLI::Range(0.0, 0.999));
  stage
      .add_param("--min-terminal-share", o.min_terminal_share,
                 "Filter terminal skeleton paths carrying less than this fraction of the vertices")
      ->check(CLI::Range(0.0, 0.999));
  stage.add_flag_param("--drop-unmatched,!--keep-unmatched", o.drop_unmatched,
                       "Filter source terminal paths whose tip has no matched target partner");
  stage
      .add_param("--min-internal-length", o.min_internal_length,
                 "Do not cut junction-to-junction paths shorter than this fraction of D")
      ->check(CLI::Range(0.0, 0.999));
  stage
      .add_param("--cut-position", o.cut_position,
                 "Where each main path is cut, as a fraction of its length from its inner end "
                 "(0.5: the centre)")
      ->check(CLI::Range(0.01, 0.99));
  stage
      .add_param("--hub-clearance", o.hub_clearance,
                 "Move a cut that lies closer than this many node radii to a node where filtered "
                 "branches hang toward the path's inner end (0: off)")
      ->check(CLI::Range(0.0, 10.0));
  stage
      .add_param("--boundary-smoothing", o.boundary_smoothing,
                 "Smoothing passes of the skeleton parameter before the cut level line is taken")
      ->check(CLI::Range(0, 1000));
  stage
      .add_param("--cut-snap", o.cut_snap,
                 "Move each cut boundary to the shortest loop around the limb within this "
                 "distance (relative to the loop's mean radius; 0: keep the level line)")
      ->check(CLI::Range(0.0, 5.0));
  stage
      .add_param("--overlap", o.overlap,
                 "How far each part grows past a cut, relative to the cut loop's mean radius")
      ->check(CLI::Range(0.0, 5.0));
  stage
      .add_param("--overlap-min-rings", o.overlap_min_rings,
                 "Each part grows at least this many rings of faces past a cut")
      ->check(CLI::Range(1, 100));
  stage
      .add_param("--min-part-faces", o.min_part_faces,
                 "Parts with fewer core faces on either mesh are merged into a neighbour")
      ->check(CLI::Range(1, 1000000));
  stage
      .add_param("--matching-points-per-loop", o.matching_points,
                 "Automatic matching points per open loop (1 or 2)")
      ->check(CLI::Range(1, 2));

  return stage.run(argc, argv, [&] {
    Stopwatch clock;
    // The meshes and the match are read at once; each get() reports its error where the read
    // was.
    auto source_future =
        std::async(std::launch::async, [&] { return load_mesh(source_mesh, MeshLoadOptions()); });
    auto target_future =
        std::async(std::launch::async, [&] { return load_mesh(target_mesh, MeshLoadOptions()); });
    auto match_future = std::async(std::launch::async, [&] {
      return read_json_document(match_path, "match", kMatchSchemaMajor);
    });
    const LoadedMesh sm = source_future.get();
    const LoadedMesh tm = target_future.get();
    if (sm.report.changed()) log_verbose(source_mesh + ": " + sm.report.summary());
    if (tm.report.changed()) log_verbose(target_mesh + ": " + tm.report.summary());
    const SkeletonInput ss = read_skeleton(source_skel, sm, "--source-mesh");
    const SkeletonInput ts = read_skeleton(target_skel, tm, "--target-mesh");
    const json match_doc = match_future.get();
    require_made_from(match_doc, match_path, "source_skeleton", ss.path, ss.sha256);
    require_made_from(match_doc, match_path, "target_skeleton", ts.path, ts.sha256);
    const SkeletonMatch match = parse_fields(match_path, [&] {
      return skeleton_match_from_json(match_doc, match_path, ss.skeleton, ts.skeleton);
    });
    UserMatchingPoints user;
    if (!mp_path.empty()) {
      const std::string text = read_file(mp_path);
      json doc;
      try {
        doc = json::parse(text);
      } catch (const json::exception& e) {
        throw InvalidInputError(mp_path, std::string("not valid JSON: ") + e.what());
      }
      user = parse_fields(mp_path, [&] { return user_matching_points_from_json(doc, mp_path); });
    }
    log_verbose("inputs read in " + std::to_string(clock.seconds()) + " s");

    Stopwatch seg_clock;
    SegmentReport report;
    const Segmentation seg = run_segment(o, sm.mesh, tm.mesh, ss.skeleton, ts.skeleton, match,
                                         mp_path.empty() ? nullptr : &user, &report);
    log_info("segmented in " + std::to_string(seg_clock.seconds()) + " s");

    Provenance prov("xparam-segment", json(o));
    prov.add_input("source_mesh", sm.path, sm.sha256);
    prov.add_input("target_mesh", tm.path, tm.sha256);
    prov.add_input("source_skeleton", ss.path, ss.sha256);
    prov.add_input("target_skeleton", ts.path, ts.sha256);
    prov.add_input("match", match_path);
    if (!mp_path.empty()) prov.add_input("matching_points", mp_path);
    if (sm.report.changed()) prov.add_repair("source_mesh", sm.report.to_json());
    if (tm.report.changed()) prov.add_repair("target_mesh", tm.report.to_json());
    prov.set_extra("segment", report.to_json());
    json doc = segmentation_to_json(seg);
    doc["provenance"] = prov.to_json();
    write_json_document(out_path, doc);
    if (!source_ply.empty()) {
      MeshWriteOptions w;
      w.vertex_colors = part_vertex_colors(seg, sm.mesh, true);
      write_mesh(source_ply, sm.mesh, w);
    }
    if (!target_ply.empty()) {
      MeshWriteOptions w;
      w.vertex_colors = part_vertex_colors(seg, tm.mesh, false);
      write_mesh(target_ply, tm.mesh, w);
    }
    log_info("wrote " + out_path + " (" + std::to_string(seg.parts.size()) + " parts) in " +
             std::to_string(clock.seconds()) + " s");
  });
}
