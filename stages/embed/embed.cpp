#include "embed.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <iomanip>
#include <sstream>
#include <thread>

#include "common/disk_embedding.h"
#include "common/errors.h"
#include "common/l2_stretch.h"
#include "common/log.h"
#include "common/mean_value_weights.h"
#include "common/parallel_for.h"

namespace xparam {

namespace {

Eigen::MatrixXd loop_points(const PartMesh& pm) {
  Eigen::MatrixXd P(static_cast<Eigen::Index>(pm.circle.size()), 3);
  for (size_t k = 0; k < pm.circle.size(); ++k)
    P.row(static_cast<Eigen::Index>(k)) = pm.mesh.V.row(pm.circle[k]);
  return P;
}

int loop_position(const PartMesh& pm, int global) {
  const int local = pm.local_vertex(global);
  for (size_t k = 0; k < pm.circle.size(); ++k)
    if (pm.circle[k] == local && local >= 0) return static_cast<int>(k);
  return -1;
}

// Arc length along the loop from position a to position b (in loop order), and the total.
double arc_between(const Eigen::MatrixXd& P, int a, int b, double* total) {
  const int n = static_cast<int>(P.rows());
  double s = 0, t = 0;
  bool reached = false;
  for (int m = 0; m < n; ++m) {
    const int i = (a + m) % n, j = (a + m + 1) % n;
    if (i == b) reached = true;
    const double l = (P.row(j) - P.row(i)).norm();
    if (!reached) s += l;
    t += l;
  }
  *total = t;
  return s;
}

std::string fmt(double x) {
  std::ostringstream os;
  os << std::setprecision(4) << x;
  return os.str();
}

}  // namespace

void matched_circles(const PartMesh& source, const PartMesh& target,
                     const std::vector<MatchingPoint>& mps, const std::string& file,
                     const std::string& where, Eigen::MatrixXd* source_circle,
                     Eigen::MatrixXd* target_circle, std::vector<double>* angles) {
  if (mps.empty() || mps.size() > 2)
    throw InvalidInputError(
        file, where + ": needs 1 or 2 matching points, has " + std::to_string(mps.size()));
  std::vector<int> ps, pt;
  for (const auto& m : mps) {
    const int a = loop_position(source, m.source_vertex);
    const int b = loop_position(target, m.target_vertex);
    if (a < 0)
      throw InvalidInputError(file, where + ": matching point source vertex " +
                                        std::to_string(m.source_vertex) +
                                        " is not on the source part's open loop");
    if (b < 0)
      throw InvalidInputError(file, where + ": matching point target vertex " +
                                        std::to_string(m.target_vertex) +
                                        " is not on the target part's open loop");
    ps.push_back(a);
    pt.push_back(b);
  }
  const Eigen::MatrixXd PS = loop_points(source), PT = loop_points(target);
  std::vector<std::pair<int, double>> as{{ps[0], 0.0}}, at{{pt[0], 0.0}};
  angles->assign(1, 0.0);
  if (mps.size() == 2) {
    if (ps[0] == ps[1] || pt[0] == pt[1])
      throw InvalidInputError(file, where + ": the two matching points coincide");
    double ls = 0, lt = 0;
    const double s = arc_between(PS, ps[0], ps[1], &ls);
    const double t = arc_between(PT, pt[0], pt[1], &lt);
    const double theta = M_PI * (s / ls + t / lt);
    as.emplace_back(ps[1], theta);
    at.emplace_back(pt[1], theta);
    angles->push_back(theta);
  }
  *source_circle = circle_by_arc_length(PS, as);
  *target_circle = circle_by_arc_length(PT, at);
}

EmbeddedSide embed_part_side(const PartMesh& pm, const Eigen::MatrixXd& circle_uv,
                             const EmbedOptions& options, const std::string& label) {
  EmbeddedSide side;
  side.vertices = pm.global_vertex;
  side.temporary_loop = pm.temporary_loop;
  side.faces = pm.mesh.F;
  side.global_faces = pm.global_face;
  side.circle = pm.circle;
  const int n = pm.num_vertices();
  EmbedSideStats& st = side.stats;
  st.vertices = n;
  st.faces = pm.num_faces();
  st.temporary_vertices = n - pm.num_real_vertices;
  st.circle_vertices = static_cast<int>(pm.circle.size());

  MeanValueReport mvr;
  EdgeWeights w = mean_value_weights(pm.mesh.V, pm.mesh.F, &mvr);
  normalize_rows(w);
  st.floored_weights = mvr.floored_weights;
  DiskSolverOptions so;
  so.kind = disk_solver_kind_from_string(options.solver);
  DiskSolver solver(w, pm.circle, so);
  Eigen::MatrixXd uv = Eigen::MatrixXd::Zero(n, 2);
  for (size_t k = 0; k < pm.circle.size(); ++k)
    uv.row(pm.circle[k]) = circle_uv.row(static_cast<Eigen::Index>(k));
  solver.solve(w, uv);
  StretchResult sr = l2_stretch(pm.mesh.V, uv, pm.mesh.F);
  st.l2_stretch_initial = sr.l2;
  FlipCount fc = count_flips(uv, pm.mesh.F);
  st.stop_reason = "iteration cap";
  if (fc.total() > 0) {
    st.stop_reason = "mean-value embedding has flipped or degenerate triangles";
  } else {
    for (int it = 0; it < options.stretch_iterations; ++it) {
      // eq. 3.7 then 3.6: w_ij / sigma_j, normalised per row.
      EdgeWeights w2 = w;
      for (int i = 0; i < n; ++i)
        for (int e = w2.offset[static_cast<size_t>(i)]; e < w2.offset[static_cast<size_t>(i) + 1];
             ++e)
          w2.weight[static_cast<size_t>(e)] /= sr.vertex[w2.neighbor[static_cast<size_t>(e)]];
      normalize_rows(w2);
      Eigen::MatrixXd uv2 = uv;
      solver.solve(w2, uv2);
      StretchResult sr2 = l2_stretch(pm.mesh.V, uv2, pm.mesh.F);
      const FlipCount fc2 = count_flips(uv2, pm.mesh.F);
      if (fc2.total() > 0) {
        st.stop_reason = "an iteration produced flipped or degenerate triangles (undone)";
        break;
      }
      if (!(sr2.l2 < sr.l2)) {
        st.stop_reason = "stretch did not decrease (iteration undone)";
        break;
      }
      const double decrease = (sr.l2 - sr2.l2) / sr.l2;
      w = std::move(w2);
      uv = std::move(uv2);
      sr = std::move(sr2);
      ++st.iterations;
      log_verbose(label + ": stretch iteration " + std::to_string(st.iterations) + ", L2 stretch " +
                  fmt(sr.l2));
      if (decrease < options.stretch_min_decrease) {
        st.stop_reason =
            "stretch decreased by less than " + fmt(100 * options.stretch_min_decrease) + "%";
        break;
      }
    }
  }
  st.l2_stretch_final = sr.l2;
  fc = count_flips(uv, pm.mesh.F);
  st.flipped = fc.flipped;
  st.degenerate = fc.degenerate;
  side.uv = uv;
  if (fc.total() > 0)
    throw AlgorithmError("embed_part_side: " + label + ": the embedding has " +
                         std::to_string(fc.flipped) + " flipped and " +
                         std::to_string(fc.degenerate) + " degenerate triangles");
  return side;
}

Embedding run_embed(const EmbedOptions& options, const Segmentation& seg, const Mesh& source,
                    const Mesh& target, const std::string& parts_file) {
  if (seg.source_vertices != source.num_vertices() || seg.source_faces != source.num_faces())
    throw InvalidInputError(parts_file, "was made for a source mesh with " +
                                            std::to_string(seg.source_vertices) + " vertices and " +
                                            std::to_string(seg.source_faces) + " faces, not " +
                                            std::to_string(source.num_vertices()) + " and " +
                                            std::to_string(source.num_faces()));
  if (seg.target_vertices != target.num_vertices() || seg.target_faces != target.num_faces())
    throw InvalidInputError(parts_file, "was made for a target mesh with " +
                                            std::to_string(seg.target_vertices) + " vertices and " +
                                            std::to_string(seg.target_faces) + " faces, not " +
                                            std::to_string(target.num_vertices()) + " and " +
                                            std::to_string(target.num_faces()));
  disk_solver_kind_from_string(options.solver);  // validate early
  const int np = static_cast<int>(seg.parts.size());
  // Local meshes and circles first (input errors, cheap, in part order).
  std::vector<PartMesh> ms(static_cast<size_t>(np)), mt(static_cast<size_t>(np));
  std::vector<Eigen::MatrixXd> cs(static_cast<size_t>(np)), ct(static_cast<size_t>(np));
  Embedding emb;
  emb.source_vertices = source.num_vertices();
  emb.source_faces = source.num_faces();
  emb.target_vertices = target.num_vertices();
  emb.target_faces = target.num_faces();
  emb.parts.resize(static_cast<size_t>(np));
  for (int k = 0; k < np; ++k) {
    const Part& p = seg.parts[static_cast<size_t>(k)];
    const std::string where = "part " + std::to_string(k);
    ms[static_cast<size_t>(k)] = build_part_mesh(source, p.source, parts_file, where + " source");
    mt[static_cast<size_t>(k)] = build_part_mesh(target, p.target, parts_file, where + " target");
    matched_circles(ms[static_cast<size_t>(k)], mt[static_cast<size_t>(k)], p.matching_points,
                    parts_file, where, &cs[static_cast<size_t>(k)], &ct[static_cast<size_t>(k)],
                    &emb.parts[static_cast<size_t>(k)].matching_angles);
    emb.parts[static_cast<size_t>(k)].id = k;
  }
  // Largest disks first (longest processing time first, so that a large side does not start
  // last and run alone); errors are reported for the lowest job (part, then source before
  // target) whatever the schedule.
  std::vector<int> order(static_cast<size_t>(2 * np));
  for (int j = 0; j < 2 * np; ++j) order[static_cast<size_t>(j)] = j;
  auto side_size = [&](int job) {
    const auto& m = job % 2 == 0 ? ms : mt;
    return m[static_cast<size_t>(job / 2)].num_vertices();
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return side_size(a) > side_size(b); });
  std::vector<std::exception_ptr> errors(static_cast<size_t>(2 * np));
  parallel_for(2 * np, options.threads, [&](int idx) {
    const int job = order[static_cast<size_t>(idx)];
    const int k = job / 2;
    const bool src = job % 2 == 0;
    try {
      const std::string label = "part " + std::to_string(k) + (src ? " source" : " target");
      EmbeddedSide side = embed_part_side(
          src ? ms[static_cast<size_t>(k)] : mt[static_cast<size_t>(k)],
          src ? cs[static_cast<size_t>(k)] : ct[static_cast<size_t>(k)], options, label);
      (src ? emb.parts[static_cast<size_t>(k)].source : emb.parts[static_cast<size_t>(k)].target) =
          std::move(side);
    } catch (...) {
      errors[static_cast<size_t>(job)] = std::current_exception();
    }
  });
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  if (options.twist_search) {
    // Turn the target disks of parts with one automatic matching point (see twist_search.h).
    parallel_for(np, options.threads, [&](int k) {
      const Part& p = seg.parts[static_cast<size_t>(k)];
      if (p.matching_points.size() != 1 || p.matching_points[0].origin != "auto") return;
      EmbeddedPart& ep = emb.parts[static_cast<size_t>(k)];
      const TwistSearchResult tw =
          twist_search(ms[static_cast<size_t>(k)], ep.source.uv, mt[static_cast<size_t>(k)],
                       ep.target.uv, options.twist);
      ep.twist = tw.angle;
      ep.twist_energy = {tw.energy_at_zero, tw.applied ? tw.energy : tw.energy_at_zero};
      if (tw.applied) ep.target.uv = rotate_uv(ep.target.uv, tw.angle);
    });
    for (const auto& p : emb.parts)
      if (!p.twist_energy.empty())
        log_verbose("part " + std::to_string(p.id) + ": target disk turned by " +
                    fmt(p.twist * 180 / M_PI) + " degrees (composite distortion " +
                    fmt(p.twist_energy[0]) + " -> " + fmt(p.twist_energy[1]) + ")");
  }
  for (const auto& p : emb.parts)
    for (int s = 0; s < 2; ++s) {
      const EmbedSideStats& st = s == 0 ? p.source.stats : p.target.stats;
      log_info("part " + std::to_string(p.id) + (s == 0 ? " source" : " target") + ": " +
               std::to_string(st.vertices) + " vertices (" + std::to_string(st.temporary_vertices) +
               " temporary), L2 stretch " + fmt(st.l2_stretch_initial) + " -> " +
               fmt(st.l2_stretch_final) + " in " + std::to_string(st.iterations) + " iterations (" +
               st.stop_reason + "), flipped " + std::to_string(st.flipped) + ", degenerate " +
               std::to_string(st.degenerate));
    }
  return emb;
}

}  // namespace xparam
