// xparam-skeletonize: curve skeleton with a dense skeleton-to-surface map (thesis §3.2).
#include <string>

#include "common/cli.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/mesh_io.h"
#include "common/skeleton.h"
#include "stages/skeletonize/skeletonize.h"

using namespace xparam;

int main(int argc, char** argv) {
  StageApp app("xparam-skeletonize",
               "Curve skeleton of a closed triangle mesh with a dense skeleton-to-surface map "
               "(schema xparam.skeleton/1): nodes, edges, branches, D, and per surface vertex its "
               "node, branch and continuous coordinate.");
  std::string mesh_path, out_path, ply_skeleton, ply_map;
  SkeletonizeOptions o;
  app.add_input("--mesh", mesh_path, "Input mesh (.off .obj .ply .stl), closed and manifold");
  app.add_output("--out", out_path, "Skeleton document (.skel.json)");
  app.add_output("--ply-skeleton", ply_skeleton,
                 "Optional: the skeleton as a PLY with vertices and edges (terminals red, "
                 "junctions blue)",
                 false);
  app.add_output("--ply-map", ply_map,
                 "Optional: the mesh coloured by skeleton position (hue: branch, brightness: "
                 "arc length along it)",
                 false);
  app.add_param("--method", o.method, "Skeleton method: mcf or levelset");
  McfOptions& m = o.mcf;
  app.add_param("--mcf-omega-l", m.omega_L, "MCF: weight of the Laplacian (smoothing) rows");
  app.add_param("--mcf-omega-h", m.omega_H, "MCF: velocity/fidelity weight (larger: slower)");
  app.add_param("--mcf-omega-m", m.omega_M, "MCF: medial attraction weight (0: off)");
  app.add_param("--mcf-min-edge-length", m.min_edge_length,
                "MCF: collapse edges shorter than this fraction of the bounding-box diagonal");
  app.add_param("--mcf-max-triangle-angle", m.max_triangle_angle,
                "MCF: split edges whose opposite angles both exceed this (degrees)");
  app.add_param("--mcf-area-tolerance", m.area_tolerance,
                "MCF: stop when the area changes by less than this fraction per step");
  app.add_param("--mcf-max-iterations", m.max_iterations, "MCF: maximum contraction steps");
  app.add_param("--mcf-max-cot", m.max_cot, "MCF: cotangent weight clamp");
#if XPARAM_SKELETONIZE_HAVE_LEVELSET
  LevelSetSkeletonOptions& l = o.levelset;
  app.add_param("--levelset-band-width", l.band_width,
                "Level set: level width as a fraction of sqrt(surface area)");
  app.add_param("--levelset-min-band-edges", l.min_band_edges,
                "Level set: lower bound of the level width in mean edge lengths");
  app.add_param("--levelset-source", l.source,
                "Level set: source choice (see stages/skeletonize/levelset_skeleton.h)");
  app.add_param("--levelset-source-vertex", l.source_vertex,
                "Level set: explicit source vertex (overrides --levelset-source if >= 0)");
#endif
  FinalizeOptions& f = o.finalize;
  app.add_param("--prune-length-ratio", f.prune_length_ratio,
                "Prune terminal branches shorter than this multiple of their junction's inscribed "
                "radius, or ending this close (in inscribed radii) to the rest of the skeleton");
  app.add_param("--prune-min-slenderness", f.prune_min_slenderness,
                "Prune terminal branches shorter than this multiple of their thickness (0: off)");
  app.add_param("--prune-vertex-fraction", f.prune_vertex_fraction,
                "Prune terminal branches owning fewer than this fraction of the vertices");
  app.add_param("--prune-min-vertices", f.prune_min_vertices,
                "Prune terminal branches owning fewer vertices than this");
  app.add_param("--centring", f.centring,
                "Node placement: inside (keep the method's position when inside the surface) or "
                "centroid (prefer the centroid of the node's vertices)");
  app.add_param("--excursion-jump-ratio", f.excursion_jump_ratio,
                "Straighten branch excursions entered and left by steps this many times the "
                "branch's median step (0: off)");
  app.add_param("--projection", f.projection,
                "Continuous coordinate: visible (nearest point of the vertex's branch it sees) or "
                "window (nearest point near the vertex's node)");
  app.add_param("--projection-window", f.projection_window,
                "Half-width (segments) of the window for the continuous coordinate projection");
  app.add_param("--coordinate-smoothing", f.coordinate_smoothing,
                "Smoothing iterations of the arc-length coordinate over each branch region");

  return app.run(argc, argv, [&] {
    if (o.method != "mcf" && o.method != "levelset")
      throw UsageError("--method must be mcf or levelset, not '" + o.method + "'");
    if (!skeletonize_method_available(o.method))
      throw UsageError("method '" + o.method + "' not available in this build");
    if (f.projection != "visible" && f.projection != "window")
      throw UsageError("--projection must be visible or window, not '" + f.projection + "'");
    LoadedMesh loaded = load_mesh(mesh_path, MeshLoadOptions());
    if (loaded.report.changed()) log_info(mesh_path + ": " + loaded.report.summary());
    Skeleton s = run_skeletonize(o, loaded.mesh);
    Provenance prov("xparam-skeletonize", json(o));
    prov.add_input("mesh", mesh_path, loaded.sha256);
    prov.add_repair("mesh", loaded.report.to_json());
    json doc = skeleton_to_json(s);
    doc["provenance"] = prov.to_json();
    write_json_document(out_path, doc);
    if (!ply_skeleton.empty()) {
      Eigen::MatrixXd P(static_cast<Eigen::Index>(s.nodes.size()), 3);
      for (size_t i = 0; i < s.nodes.size(); ++i)
        P.row(static_cast<Eigen::Index>(i)) = s.nodes[i].position.transpose();
      Eigen::MatrixXi E(static_cast<Eigen::Index>(s.edges.size()), 2);
      for (size_t i = 0; i < s.edges.size(); ++i)
        E.row(static_cast<Eigen::Index>(i)) << s.edges[i][0], s.edges[i][1];
      write_ply_graph(ply_skeleton, P, E, skeleton_node_colors(s));
    }
    if (!ply_map.empty()) {
      MeshWriteOptions w;
      w.vertex_colors = skeleton_map_colors(s);
      write_mesh(ply_map, loaded.mesh, w);
    }
  });
}
