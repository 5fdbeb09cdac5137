#include "relax.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <iomanip>
#include <memory>
#include <sstream>

#include "common/disk_embedding.h"
#include "common/errors.h"
#include "common/l2_stretch.h"
#include "common/locate_in_triangulation.h"
#include "common/log.h"
#include "common/mean_value_weights.h"
#include "common/parallel_for.h"

namespace xparam {
namespace {

std::string fmt(double x, int precision = 4) {
  std::ostringstream os;
  os << std::setprecision(precision) << x;
  return os.str();
}

// What the reweighting and the energy need about one disk's current state.
struct Evaluation {
  std::vector<PointLocation> where;  // per local vertex, in the other disk
  Eigen::MatrixXd p2;                // #n by 3 other-skeleton points of the images
  StretchResult stretch;
  double M = 1;              // inlier mean of the vertex stretch
  double mapping_error = 0;  // mean e_i over real vertices
  double mean_stretch = 0;   // mean sigma_i over real vertices
};

// One disk being relaxed against the other.
struct Side {
  const PartMesh* mesh = nullptr;
  Eigen::MatrixXd uv;
  EdgeWeights w;
  std::unique_ptr<DiskSolver> solver;
  std::unique_ptr<TriangleLocator> locator;  // of this disk, for the other side's queries
  std::vector<char> fixed;
  const Eigen::MatrixXd* goal = nullptr;        // per local vertex: point on the other skeleton
  const Eigen::MatrixXd* own_points = nullptr;  // per local vertex: point on its own skeleton
  double invD = 1;                              // 1 / D of the other skeleton
  std::vector<int> hint;                        // location hints in the other disk
  Evaluation ev;
  double M0 = 1;
  int floored = 0;
  double locate_seconds = 0;
};

void init_side(Side& s, const PartMesh& pm, const Eigen::MatrixXd& uv, const Eigen::MatrixXd& goal,
               const Eigen::MatrixXd& own_points, double D, DiskSolverKind kind) {
  s.mesh = &pm;
  s.uv = uv;
  s.goal = &goal;
  s.own_points = &own_points;
  s.invD = 1.0 / D;
  // w^0: mean-value weights of the embedded disk (2D): they reproduce it exactly.
  MeanValueReport mvr;
  s.w = mean_value_weights(uv, pm.mesh.F, &mvr);
  s.floored = mvr.floored_weights;
  normalize_rows(s.w);
  s.fixed.assign(static_cast<size_t>(pm.num_vertices()), 0);
  for (int c : pm.circle) s.fixed[static_cast<size_t>(c)] = 1;
  DiskSolverOptions so;
  so.kind = kind;
  s.solver = std::make_unique<DiskSolver>(s.w, pm.circle, so);
  // Re-solve once with w^0 so that uv is exactly the solver's fixed point (removes the
  // round-off between the stored embedding and the solution for its own weights).
  s.solver->solve(s.w, s.uv);
  s.locator = std::make_unique<TriangleLocator>(s.uv, pm.mesh.F, /*convex=*/true);
  s.hint.assign(static_cast<size_t>(pm.num_vertices()), -1);
}

// Locates a's vertices in b's disk and measures a's stretch.
void evaluate(Side& a, const Side& b) {
  const int n = a.mesh->num_vertices();
  Evaluation& ev = a.ev;
  Stopwatch sw;
  ev.where.resize(static_cast<size_t>(n));
  ev.p2.resize(n, 3);
  const Eigen::MatrixXi& FB = b.mesh->mesh.F;
  for (int i = 0; i < n; ++i) {
    const PointLocation loc =
        b.locator->locate(a.uv.row(i).transpose(), a.hint[static_cast<size_t>(i)]);
    a.hint[static_cast<size_t>(i)] = loc.face;
    ev.where[static_cast<size_t>(i)] = loc;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) p += loc.bary[k] * b.own_points->row(FB(loc.face, k)).transpose();
    ev.p2.row(i) = p.transpose();
  }
  a.locate_seconds += sw.seconds();
  ev.stretch = l2_stretch(a.mesh->mesh.V, a.uv, a.mesh->mesh.F);
  ev.M = interquartile_inlier_mean(
      std::vector<double>(ev.stretch.vertex.data(), ev.stretch.vertex.data() + n));
  if (!(ev.M > 0)) ev.M = 1;
  double em = 0, es = 0;
  const int nr = a.mesh->num_real_vertices;
  for (int i = 0; i < nr; ++i) {
    em += (a.goal->row(i) - ev.p2.row(i)).norm() * a.invD;
    es += ev.stretch.vertex[i];
  }
  ev.mapping_error = em / std::max(1, nr);
  ev.mean_stretch = es / std::max(1, nr);
}

double energy(const Side& s, const RelaxOptions& o) {
  return o.mapping_weight * s.ev.mapping_error + o.stretch_weight * s.ev.mean_stretch / s.M0;
}

// eq. 3.8 on every interior row (with the step exponent), then eq. 3.6, then the floor.
void reweight(Side& s, const RelaxOptions& o, const std::string& label, int it) {
  const int n = s.mesh->num_vertices();
  EdgeWeights& w = s.w;
  const Evaluation& ev = s.ev;
  // den^(-step); the common exponents without std::pow.
  auto scale = [&](double den) {
    if (o.step == 1.0) return 1.0 / den;
    if (o.step == 0.5) return 1.0 / std::sqrt(den);
    if (o.step == 0.25) return 1.0 / std::sqrt(std::sqrt(den));
    return std::pow(den, -o.step);
  };
  for (int i = 0; i < n; ++i) {
    if (s.fixed[static_cast<size_t>(i)]) continue;
    const int b = w.offset[static_cast<size_t>(i)], e = w.offset[static_cast<size_t>(i) + 1];
    double wmax = 0;
    for (int q = b; q < e; ++q) {
      const int j = w.neighbor[static_cast<size_t>(q)];
      const double Em = (s.goal->row(i) - ev.p2.row(j)).norm() * s.invD;
      const double Es = ev.stretch.vertex[j] / ev.M;
      const double den = o.mapping_weight * Em + o.stretch_weight * Es;
      if (!(den > 0) || !std::isfinite(den))
        throw AlgorithmError("relax_part: " + label + ": reweighting denominator " + fmt(den) +
                             " is not positive on edge (" + std::to_string(i) + ", " +
                             std::to_string(j) + ") in iteration " + std::to_string(it));
      double& x = w.weight[static_cast<size_t>(q)];
      x *= scale(den);
      wmax = std::max(wmax, x);
    }
    double sum = 0;
    const double floor = wmax * o.weight_floor;
    for (int q = b; q < e; ++q) {
      double& x = w.weight[static_cast<size_t>(q)];
      if (x < floor) {
        x = floor;
        ++s.floored;
      }
      sum += x;
    }
    for (int q = b; q < e; ++q) {
      double& x = w.weight[static_cast<size_t>(q)];
      x /= sum;
      if (!(x > 0) || !std::isfinite(x))
        throw AlgorithmError("relax_part: " + label + ": weight of edge (" + std::to_string(i) +
                             ", " + std::to_string(w.neighbor[static_cast<size_t>(q)]) +
                             ") is not positive in iteration " + std::to_string(it));
    }
  }
}

// Runs a() and b(), on two threads with `split`. The two must touch disjoint state; a's
// exception takes precedence (parallel_for's rule).
void run_pair(bool split, const std::function<void()>& a, const std::function<void()>& b) {
  parallel_invoke({a, b}, split ? 2 : 1);
}

// Parts below this many source + target local vertices never split their two disks over two
// threads (the thread start would cost more than it saves).
constexpr int kSplitVertices = 4000;

PartMap relax_part_impl(const RelaxOptions& o, const RelaxPartInput& in, const std::string& label,
                        RelaxTrace* trace, const std::function<bool()>& spare_thread);

}  // namespace

double interquartile_inlier_mean(std::vector<double> v) {
  if (v.empty()) return 1.0;
  std::sort(v.begin(), v.end());
  auto quantile = [&](double q) {
    const double pos = q * static_cast<double>(v.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
  };
  const double q1 = quantile(0.25), q3 = quantile(0.75), iqr = q3 - q1;
  const double lo = q1 - 1.5 * iqr, hi = q3 + 1.5 * iqr;
  double s = 0;
  size_t c = 0;
  for (double x : v)
    if (x >= lo && x <= hi) {
      s += x;
      ++c;
    }
  return c > 0 ? s / static_cast<double>(c) : 1.0;
}

PartMap relax_part(const RelaxOptions& o, const RelaxPartInput& in, const std::string& label,
                   RelaxTrace* trace) {
  return relax_part_impl(o, in, label, trace, [&] { return o.threads > 1; });
}

namespace {

// relax_part; the source and the target disk are processed on two threads in every phase
// (initialisation, reweighting and solve, evaluation) in which spare_thread() says a core is
// idle. Each disk's computation is the same either way, so the result does not depend on it.
PartMap relax_part_impl(const RelaxOptions& o, const RelaxPartInput& in, const std::string& label,
                        RelaxTrace* trace, const std::function<bool()>& spare_thread) {
  Stopwatch total;
  const PartMesh& S = in.source;
  const PartMesh& T = in.target;
  const bool both = o.relax_target;
  if (in.source_uv.rows() != S.num_vertices() || in.goal.rows() != S.num_vertices() ||
      in.target_uv.rows() != T.num_vertices() ||
      in.target_skeleton_points.rows() != T.num_vertices() ||
      (both && (in.target_goal.rows() != T.num_vertices() ||
                in.source_skeleton_points.rows() != S.num_vertices())))
    throw AlgorithmError("relax_part: " + label + ": input sizes do not match the part meshes");
  if (!(in.D > 0) || (both && !(in.D_source > 0)))
    throw AlgorithmError("relax_part: " + label + ": D must be positive");
  const DiskSolverKind kind = disk_solver_kind_from_string(o.solver);

  const bool large = both && S.num_vertices() + T.num_vertices() >= kSplitVertices;
  auto split = [&] { return large && spare_thread(); };
  Side src, tgt;
  if (both) {
    run_pair(
        split(),
        [&] { init_side(src, S, in.source_uv, in.goal, in.source_skeleton_points, in.D, kind); },
        [&] {
          init_side(tgt, T, in.target_uv, in.target_goal, in.target_skeleton_points, in.D_source,
                    kind);
        });
  } else {
    init_side(src, S, in.source_uv, in.goal, in.source_skeleton_points, in.D, kind);
    // Static target: only its disk and skeleton points are used.
    tgt.mesh = &T;
    tgt.uv = in.target_uv;
    tgt.own_points = &in.target_skeleton_points;
    tgt.locator = std::make_unique<TriangleLocator>(tgt.uv, T.mesh.F, /*convex=*/true);
  }
  // Both disks against the other's current state (evaluate(a, b) writes only a's evaluation
  // and hints and b's locator, so the two run independently).
  auto evaluate_both = [&] {
    if (both)
      run_pair(
          split(), [&] { evaluate(src, tgt); }, [&] { evaluate(tgt, src); });
    else
      evaluate(src, tgt);
  };
  evaluate_both();
  src.M0 = src.ev.M;
  tgt.M0 = both ? tgt.ev.M : 1;
  PartMapStats st;
  st.target_relaxed = both;
  st.mapping_error_initial = src.ev.mapping_error;
  st.stretch_initial = src.ev.stretch.l2;
  if (both) {
    st.target_mapping_error_initial = tgt.ev.mapping_error;
    st.target_stretch_initial = tgt.ev.stretch.l2;
  }
  auto total_energy = [&] { return energy(src, o) + (both ? energy(tgt, o) : 0.0); };
  auto flips = [&](const Eigen::MatrixXd& us, const Eigen::MatrixXd* ut) {
    int f = count_flips(us, S.mesh.F).total();
    if (ut) f += count_flips(*ut, T.mesh.F).total();
    return f;
  };
  double E = total_energy();
  st.energy_initial = E;
  st.stop_reason = "iteration cap";
  if (trace) {
    trace->mapping_error.push_back(src.ev.mapping_error);
    trace->stretch.push_back(src.ev.stretch.l2);
    trace->energy.push_back(E);
    trace->max_displacement.push_back(0);
    trace->flips.push_back(flips(src.uv, both ? &tgt.uv : nullptr));
  }
  Progress progress("relax " + label);
  const bool verbose = log_level() >= LogLevel::kVerbose;
  // The lowest-energy state so far (the result).
  struct Best {
    Eigen::MatrixXd us, ut;
    Evaluation es, et;
    double E;
    int it = 0;
  } best{src.uv, tgt.uv, src.ev, tgt.ev, E, 0};
  for (int it = 1; it <= o.max_iterations; ++it) {
    Eigen::MatrixXd us, ut;
    int flips_s = 0, flips_t = 0;
    auto step_source = [&] {
      reweight(src, o, label + " source", it);
      us = src.uv;
      src.solver->solve(src.w, us);
      flips_s = count_flips(us, S.mesh.F).total();
    };
    if (both) {
      run_pair(split(), step_source, [&] {
        reweight(tgt, o, label + " target", it);
        ut = tgt.uv;
        tgt.solver->solve(tgt.w, ut);
        flips_t = count_flips(ut, T.mesh.F).total();
      });
    } else {
      step_source();
    }
    const int nflip = flips_s + flips_t;
    if (trace) trace->flips.push_back(nflip);
    if (nflip > 0) {
      log_warning(label + ": iteration " + std::to_string(it) + " folded " + std::to_string(nflip) +
                  " triangles (numerical); undone, stopping");
      st.stop_reason = "iteration " + std::to_string(it) + " folded a disk (undone)";
      break;
    }
    double disp = (us - src.uv).rowwise().norm().maxCoeff();
    src.uv = std::move(us);
    if (both) {
      disp = std::max(disp, (ut - tgt.uv).rowwise().norm().maxCoeff());
      tgt.uv = std::move(ut);
      tgt.locator->update_positions(tgt.uv);
      src.locator->update_positions(src.uv);
    }
    evaluate_both();
    const double E2 = total_energy();
    const double rel = std::abs(E2 - E) / std::max(std::abs(E), 1e-300);
    E = E2;
    st.iterations = it;
    st.max_displacement_last = disp;
    if (trace) {
      trace->mapping_error.push_back(src.ev.mapping_error);
      trace->stretch.push_back(src.ev.stretch.l2);
      trace->energy.push_back(E);
      trace->max_displacement.push_back(disp);
    }
    progress.update(it,
                    "mean mapping error " + fmt(src.ev.mapping_error) +
                        (both ? " (target " + fmt(tgt.ev.mapping_error) + ")" : std::string()) +
                        ", mean stretch " + fmt(src.ev.mean_stretch / src.M0) + " (L2 " +
                        fmt(src.ev.stretch.l2) + "), max displacement " + fmt(disp, 3) +
                        (verbose ? ", flips " + std::to_string(nflip) : std::string()),
                    verbose);
    if (E < best.E) {
      best.us = src.uv;
      best.es = src.ev;
      if (both) {
        best.ut = tgt.uv;
        best.et = tgt.ev;
      }
      best.E = E;
      best.it = it;
    }
    if (disp < o.displacement_tolerance && rel < o.energy_tolerance) {
      st.converged = true;
      st.stop_reason =
          "converged (max displacement " + fmt(disp, 3) + ", energy change " + fmt(rel, 3) + ")";
      break;
    }
    if (it - best.it >= o.patience) {
      st.stop_reason = "energy above its minimum (iteration " + std::to_string(best.it) + ") for " +
                       std::to_string(o.patience) + " iterations";
      break;
    }
  }
  // Result: the lowest-energy state.
  src.uv = std::move(best.us);
  src.ev = std::move(best.es);
  if (both) {
    tgt.uv = std::move(best.ut);
    tgt.ev = std::move(best.et);
  }
  E = best.E;
  st.best_iteration = best.it;
  st.mapping_error_final = src.ev.mapping_error;
  st.stretch_final = src.ev.stretch.l2;
  if (both) {
    st.target_mapping_error_final = tgt.ev.mapping_error;
    st.target_stretch_final = tgt.ev.stretch.l2;
  }
  st.energy_final = E;
  st.floored_weights = src.floored + tgt.floored;
  const FlipCount fc = count_flips(src.uv, S.mesh.F);
  st.flipped = fc.flipped;
  st.degenerate = fc.degenerate;

  const int n = S.num_vertices();
  const Eigen::MatrixXi& FT = T.mesh.F;
  PartMap pm;
  pm.vertices = S.global_vertex;
  pm.uv = src.uv;
  pm.target_vertices = T.global_vertex;
  pm.target_faces = FT;
  pm.target_uv = tgt.uv;
  pm.point.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    const PointLocation& loc = src.ev.where[static_cast<size_t>(i)];
    pm.local_face.push_back(loc.face);
    pm.target_face.push_back(T.global_face[static_cast<size_t>(loc.face)]);
    pm.bary.push_back(loc.bary);
    pm.outside.push_back(loc.inside ? 0.0 : loc.distance);
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) p += loc.bary[k] * T.mesh.V.row(FT(loc.face, k)).transpose();
    pm.point.row(i) = p.transpose();
    if (i < S.num_real_vertices) {
      if (!loc.inside) ++st.outside_vertices;
      if (pm.target_face.back() < 0) ++st.temporary_images;
    }
  }
  pm.stats = st;
  DiskSolverStats ss = src.solver->stats();
  if (both) {
    const DiskSolverStats& ts = tgt.solver->stats();
    ss.factorizations += ts.factorizations;
    ss.iterations += ts.iterations;
    ss.preconditioner_applications += ts.preconditioner_applications;
    ss.factor_seconds += ts.factor_seconds;
    ss.solve_seconds += ts.solve_seconds;
    ss.factor_nonzeros += ts.factor_nonzeros;
  }
  const double locate_seconds = src.locate_seconds + tgt.locate_seconds;
  if (trace) {
    trace->seconds_solve = ss.factor_seconds + ss.solve_seconds;
    trace->seconds_locate = locate_seconds;
    trace->seconds_total = total.seconds();
    trace->factorizations = ss.factorizations;
    trace->solver_iterations = ss.iterations;
  }
  log_verbose(label + ": " + std::to_string(n) + " source vertices, " +
              std::to_string(ss.factorizations) + " factorizations, " +
              std::to_string(ss.iterations) + " Krylov steps, " +
              std::to_string(ss.preconditioner_applications) + " preconditioner solves" +
              (ss.factor_nonzeros > 0
                   ? " (factors: " + std::to_string(ss.factor_nonzeros) + " nonzeros in L)"
                   : std::string()) +
              ", solve " + fmt(ss.factor_seconds + ss.solve_seconds, 3) + " s (factor " +
              fmt(ss.factor_seconds, 3) + " s), locate " + fmt(locate_seconds, 3) + " s, total " +
              fmt(total.seconds(), 3) + " s");
  return pm;
}

}  // namespace

std::vector<RelaxPartInput> prepare_relax(const Segmentation& seg, const Embedding& emb,
                                          const Mesh& source, const Mesh& target,
                                          const Skeleton& ssk, const Skeleton& tsk,
                                          const SkeletonMatch& match, const RelaxFiles& files,
                                          int threads) {
  auto counts = [](const Mesh& m) {
    return std::to_string(m.num_vertices()) + " vertices and " + std::to_string(m.num_faces()) +
           " faces";
  };
  if (seg.source_vertices != source.num_vertices() || seg.source_faces != source.num_faces())
    throw InvalidInputError(files.parts,
                            "was made for a different source mesh (it has " + counts(source) + ")");
  if (seg.target_vertices != target.num_vertices() || seg.target_faces != target.num_faces())
    throw InvalidInputError(files.parts,
                            "was made for a different target mesh (it has " + counts(target) + ")");
  if (emb.source_vertices != source.num_vertices() || emb.source_faces != source.num_faces() ||
      emb.target_vertices != target.num_vertices() || emb.target_faces != target.num_faces())
    throw InvalidInputError(files.embedding, "was made for different meshes");
  if (emb.parts.size() != seg.parts.size())
    throw InvalidInputError(files.embedding, "has " + std::to_string(emb.parts.size()) +
                                                 " parts, " + files.parts + " has " +
                                                 std::to_string(seg.parts.size()));
  if (ssk.mesh_vertices != source.num_vertices() ||
      static_cast<int>(ssk.vertex_coord.size()) != source.num_vertices())
    throw InvalidInputError(files.source_skeleton, "was made for a different source mesh (" +
                                                       std::to_string(ssk.mesh_vertices) +
                                                       " vertices)");
  if (tsk.mesh_vertices != target.num_vertices() ||
      static_cast<int>(tsk.vertex_coord.size()) != target.num_vertices())
    throw InvalidInputError(files.target_skeleton, "was made for a different target mesh (" +
                                                       std::to_string(tsk.mesh_vertices) +
                                                       " vertices)");
  if (!(tsk.D > 0))
    throw InvalidInputError(files.target_skeleton, "has a non-positive skeleton length D");
  if (match.source_to_target.size() != ssk.nodes.size() ||
      match.target_to_source.size() != tsk.nodes.size())
    throw InvalidInputError(files.match, "does not map every skeleton node");
  if (!(ssk.D > 0))
    throw InvalidInputError(files.source_skeleton, "has a non-positive skeleton length D");
  // Per source vertex: where its skeleton coordinate lands on the target skeleton.
  std::vector<Eigen::Vector3d> goal_global(static_cast<size_t>(source.num_vertices()));
  for (int v = 0; v < source.num_vertices(); ++v)
    goal_global[static_cast<size_t>(v)] =
        map_source_coordinate(match, ssk, ssk.vertex_coord[static_cast<size_t>(v)]);

  std::vector<Eigen::Vector3d> target_goal_global(static_cast<size_t>(target.num_vertices()));
  for (int v = 0; v < target.num_vertices(); ++v)
    target_goal_global[static_cast<size_t>(v)] =
        map_target_coordinate(match, tsk, tsk.vertex_coord[static_cast<size_t>(v)]);

  std::vector<RelaxPartInput> out(seg.parts.size());
  // Independent per part; the error of the lowest part is reported.
  parallel_for(static_cast<int>(seg.parts.size()), threads, [&](int kk) {
    const size_t k = static_cast<size_t>(kk);
    const Part& p = seg.parts[k];
    const EmbeddedPart& ep = emb.parts[k];
    RelaxPartInput& in = out[k];
    const std::string where = "part " + std::to_string(k);
    in.source = build_part_mesh(source, p.source, files.parts, where + " source");
    in.target = build_part_mesh(target, p.target, files.parts, where + " target");
    auto same = [&](const PartMesh& pm, const EmbeddedSide& es, const std::string& side) {
      if (pm.global_vertex != es.vertices || pm.mesh.F != es.faces || pm.circle != es.circle)
        throw InvalidInputError(files.embedding, where + " " + side + " does not match " +
                                                     files.parts + " (re-run xparam-embed)");
      if (count_flips(es.uv, es.faces).total() > 0)
        throw InvalidInputError(files.embedding,
                                where + " " + side + " has flipped or degenerate triangles");
    };
    same(in.source, ep.source, "source");
    same(in.target, ep.target, "target");
    in.source_uv = ep.source.uv;
    in.target_uv = ep.target.uv;
    in.D = tsk.D;
    auto fill = [](const PartMesh& pm, const std::vector<PartBoundary>& loops,
                   const std::function<Eigen::Vector3d(int)>& of_global, Eigen::MatrixXd& P) {
      P.resize(pm.num_vertices(), 3);
      for (int i = 0; i < pm.num_real_vertices; ++i)
        P.row(i) = of_global(pm.global_vertex[static_cast<size_t>(i)]).transpose();
      for (int i = pm.num_real_vertices; i < pm.num_vertices(); ++i) {
        const auto& loop =
            loops[static_cast<size_t>(pm.temporary_loop[static_cast<size_t>(i)])].vertices;
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (int g : loop) c += of_global(g);
        P.row(i) = (c / static_cast<double>(loop.size())).transpose();
      }
    };
    fill(
        in.source, p.source.boundaries, [&](int g) { return goal_global[static_cast<size_t>(g)]; },
        in.goal);
    fill(
        in.target, p.target.boundaries,
        [&](int g) { return tsk.vertex_coord[static_cast<size_t>(g)].point; },
        in.target_skeleton_points);
    fill(
        in.source, p.source.boundaries,
        [&](int g) { return ssk.vertex_coord[static_cast<size_t>(g)].point; },
        in.source_skeleton_points);
    fill(
        in.target, p.target.boundaries,
        [&](int g) { return target_goal_global[static_cast<size_t>(g)]; }, in.target_goal);
    in.D_source = ssk.D;
  });
  return out;
}

PartMapSet run_relax(const RelaxOptions& options, const Segmentation& seg,
                     const Embedding& embedding, const Mesh& source, const Mesh& target,
                     const Skeleton& source_skeleton, const Skeleton& target_skeleton,
                     const SkeletonMatch& match, const RelaxFiles& files) {
  disk_solver_kind_from_string(options.solver);  // validate early
  std::vector<RelaxPartInput> inputs =
      prepare_relax(seg, embedding, source, target, source_skeleton, target_skeleton, match, files,
                    options.threads);
  PartMapSet out;
  out.source_vertices = source.num_vertices();
  out.source_faces = source.num_faces();
  out.target_vertices = target.num_vertices();
  out.target_faces = target.num_faces();
  out.parts.resize(inputs.size());
  // Largest part pairs first (longest processing time first; the order does not change any
  // part's result). Once every part has started, a part that runs while a worker is idle
  // splits its two disks over two threads (relax_part_impl), so the last large part does not
  // run alone on one core.
  const int np = static_cast<int>(inputs.size());
  std::vector<int> order(static_cast<size_t>(np));
  for (int k = 0; k < np; ++k) order[static_cast<size_t>(k)] = k;
  auto cost = [&](int k) {
    const RelaxPartInput& in = inputs[static_cast<size_t>(k)];
    return static_cast<long long>(in.source.num_vertices()) + in.target.num_vertices();
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return cost(a) > cost(b); });
  std::atomic<int> started{0}, running{0};
  std::vector<std::exception_ptr> errors(static_cast<size_t>(np));
  const int threads = std::max(1, options.threads);
  auto spare = [&] { return threads > 1 && started.load() >= np && running.load() < threads; };
  parallel_for(np, threads, [&](int idx) {
    const int k = order[static_cast<size_t>(idx)];
    ++running;
    ++started;
    try {
      PartMap pm = relax_part_impl(options, inputs[static_cast<size_t>(k)],
                                   "part " + std::to_string(k), nullptr, spare);
      pm.id = k;
      out.parts[static_cast<size_t>(k)] = std::move(pm);
    } catch (...) {
      errors[static_cast<size_t>(k)] = std::current_exception();
    }
    --running;
  });
  // The error of the lowest part, whatever the schedule.
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  for (const auto& p : out.parts) {
    const PartMapStats& s = p.stats;
    log_info("part " + std::to_string(p.id) + ": " + std::to_string(p.vertices.size()) +
             " source vertices, mapping error " + fmt(s.mapping_error_initial) + " -> " +
             fmt(s.mapping_error_final) + ", L2 stretch " + fmt(s.stretch_initial) + " -> " +
             fmt(s.stretch_final) + ", " + std::to_string(s.iterations) + " iterations (" +
             s.stop_reason + "), " + std::to_string(s.outside_vertices) + " outside, " +
             std::to_string(s.temporary_images) + " on fan triangles");
  }
  return out;
}

}  // namespace xparam
