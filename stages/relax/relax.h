// Relaxation of the part disks against each other (thesis §3.4.2, eqs. 3.8-3.10): iterative
// reweighting of a disk's one-ring weights by the mapping error (distance on the other mesh's
// skeleton between where a vertex's own skeleton coordinate maps and where its neighbour
// currently lands) and the stretch error, re-solving eq. 3.3 each time.
//
// Per part and iteration k, for the source disk (w^0: the mean-value weights of the embedded
// disk itself, computed in 2D, which reproduce the embedding exactly by linear precision, so
// the embed stage's final weights need not be stored):
//   p1_i   = map_source_coordinate(match, S_skel, S_skel.vertex_coord[v_i])       (fixed)
//   p2_j   = target-skeleton point of the target surface point where u_j lands: u_j located
//            in the target disk, the barycentric interpolation of the target skeleton's
//            vertex_coord[].point of that target triangle's corners
//   E_m(i,j) = |p1_i - p2_j| / D_target                                           (eq. 3.9)
//   E_s(j)   = sigma_j / M, sigma the per-vertex L2 stretch of the source disk, M the mean of
//              the IQR inliers of all sigma (Q1 - 1.5 IQR .. Q3 + 1.5 IQR)            (eq. 3.10)
//   w'_ij    = w_ij * (w_m E_m(i,j) + w_s E_s(j))^(-step), normalised per row, floored
//              (eq. 3.8 is step = 1)
// Temporary fan vertices get the mean of their loop's vertices' skeleton points, so E_m is
// defined everywhere.
//
// With relax_target (the default), the target disk is relaxed the same way at the same time,
// with the roles swapped (map_target_coordinate, the source skeleton, D_source), each disk
// against the other's previous state ("improve the result on the source and target", §3.4.2).
// Why: the stretch term keeps changing a disk (it is a continued YBS iteration), so relaxing
// only the source moves it away from an identical target: on a 1000-vertex capsule half
// against an identical copy the one-sided relaxation drifted to a mean image error of 0.3-3.4
// edge lengths (depending on `step`); relaxing both keeps the identity exactly, and a rotated
// and scaled copy to round-off. Against ground truth (TOSCA, vertex i <-> i), mean image error
// in % of the target's bounding-box diagonal, embedding only / one-sided / both:
// wolf0->wolf1 0.78 / 0.97 / 0.62, horse0->horse5 2.17 / 2.53 / 1.62: relaxing only the source
// made the maps worse than no relaxation at all.
//
// Why step < 1: eq. 3.8 is an integral controller on the weights; with step = 1 it oscillated
// with period 2 after ~30 iterations on that capsule half (vertices jumping by 0.1 disk radius
// between iterations, the stretch rising from 1.40 to 1.85); 0.25 and 0.5 are stable there.
// 0.5 reaches the energy minimum in about half the iterations of 0.25 with the same accuracy
// on wolf and horse (0.62 and 1.62 % above).
//
// Energy (for the stop rule and the report), per disk: E = w_m * mean_i e_i +
// w_s * mean_i sigma_i / M_0 over the real vertices, e_i = |p1_i - p2_i| / D the mapping error
// of vertex i and M_0 the inlier mean of the initial stretch; the two disks' energies are added.
// Stop when both the largest vertex displacement of an iteration is below
// `displacement_tolerance` (the disk has radius 1) and the relative energy change is below
// `energy_tolerance` (converged), when the energy has not improved on its best value for
// `patience` iterations, or after `max_iterations`; the result is the state with the lowest
// energy. Why the last two: the reweighting does not settle; the stretch term keeps acting like
// continued YBS iterations, and on a capsule half against a differently meshed copy the
// mapping error and the true image error both reached their minimum after 5-20 iterations
// (step 0.25) and then grew again (the energy minimum falls in that range); on wolf and horse
// patience 3, 5 and 10 gave the same accuracy. An iteration that
// folds a disk (impossible in exact arithmetic: positive weights, convex boundary) is undone
// and ends the relaxation.
#pragma once

#include <string>
#include <vector>

#include "common/embedding_io.h"
#include "common/json_io.h"
#include "common/mesh.h"
#include "common/part_mesh.h"
#include "common/partmap_io.h"
#include "common/parts.h"
#include "common/skeleton.h"
#include "common/skeleton_match.h"

namespace xparam {

struct RelaxOptions {
  /// w_m of eq. 3.8: weight of the mapping error. Since embed turns the target disks to the
  /// least-distorted twist (so the stretch term no longer has a twist to undo), a mapping error
  /// weighted above the stretch is better. Development pairs (wolf, horse, cat5k, cat<->lion),
  /// seeds 1/2/3/7 and unshuffled, mean error at w_m = 1 / 2 / 2.5 / 3 / 4: cat5k 0.0387 /
  /// 0.0342 / 0.0332 / 0.0328 / 0.0344, horse 0.0154 / 0.0141 / 0.0138 / 0.0138 / 0.0140; flips
  /// summed over those 23 runs 14 / 8 / 7 / 19 / 19; CGAL example pairs' flips 145 / 103 / 78 /
  /// 95 / -.
  double mapping_weight = 2.5;
  /// w_s of eq. 3.8: weight of the stretch error. The thesis sets it a little above w_m
  /// (the mapping error has no orientation information); that was this default before the
  /// twist search (w_m = 1).
  double stretch_weight = 1.2;
  /// Exponent of the reweighting factor (1: eq. 3.8 as printed, which oscillates; see above).
  double step = 0.5;
  /// Relax the target disk too, symmetrically (see above); false: the target stays as embedded.
  bool relax_target = true;
  /// Iteration cap.
  int max_iterations = 100;
  /// Converged when the largest source vertex displacement of an iteration is below this
  /// (unit disk) ...
  double displacement_tolerance = 1e-4;
  /// ... and the relative change of the energy is below this.
  double energy_tolerance = 1e-4;
  /// Stop when the energy has not gone below its best value for this many iterations; the
  /// state with the lowest energy is the result.
  int patience = 3;
  /// Every updated weight is kept at least this fraction of the largest weight of its row, so
  /// that repeated reweighting cannot underflow a weight to zero.
  double weight_floor = 1e-12;
  /// Linear solver for eq. 3.3: "lu", "gmres-lu", "bicgstab-lu", "gmres-ldlt", "ldu" or
  /// "gmres-ldu" (common/disk_embedding.h). gmres-ldu: GMRES preconditioned by a stale
  /// supernodal AMD-ordered LDU factor. CPU time of the whole stage, one thread: tosca
  /// horse0->horse5 0.80 s against 0.78 s for ldu (exact, refactorised every iteration) and
  /// 1.10 s for gmres-lu (the old default); the 111k-vertex subdivided cat pair 6.9 s against
  /// 8.3 s and 11.4 s; the 210k-vertex subdivided david pair (two threads) 17.0 s against
  /// 19.7 s (ldu). Positions within 1e-8 of ldu's.
  std::string solver = "gmres-ldu";
  /// Worker threads over the part pairs (results do not depend on it).
  int threads = 2;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(RelaxOptions, mapping_weight, stretch_weight, step, relax_target,
                                   max_iterations, displacement_tolerance, energy_tolerance,
                                   patience, weight_floor, solver, threads)

/// One part pair, ready to relax.
struct RelaxPartInput {
  PartMesh source;            ///< source local mesh (build_part_mesh)
  PartMesh target;            ///< target local mesh
  Eigen::MatrixXd source_uv;  ///< #source local by 2 embedded positions (valid embedding)
  Eigen::MatrixXd target_uv;  ///< #target local by 2 embedded positions (valid embedding)
  Eigen::MatrixXd goal;       ///< #source local by 3: p1, the target-skeleton point each source
                              ///< vertex's skeleton coordinate maps to
  Eigen::MatrixXd target_skeleton_points;  ///< #target local by 3: skeleton point of each target
                                           ///< local vertex (vertex_coord[].point)
  double D = 1;  ///< normaliser of the source's E_m: the target skeleton's D
  // For relax_target (the roles swapped):
  Eigen::MatrixXd target_goal;  ///< #target local by 3: the source-skeleton point each target
                                ///< vertex's skeleton coordinate maps to
  Eigen::MatrixXd source_skeleton_points;  ///< #source local by 3: skeleton point of each source
                                           ///< local vertex
  double D_source = 1;  ///< normaliser of the target's E_m: the source skeleton's D
};

/// Per-iteration record (for tests and benchmarks); entry 0 is the initial state. Mapping
/// error and stretch of the source disk; energy of both disks.
struct RelaxTrace {
  std::vector<double> mapping_error, stretch, energy, max_displacement;
  std::vector<int> flips;  ///< flipped + degenerate triangles of both disks after each solve
  double seconds_solve = 0, seconds_locate = 0, seconds_total = 0;
  int factorizations = 0, solver_iterations = 0;
};

/// Relaxes one part pair. Throws AlgorithmError naming `label` on a non-positive weight or a
/// failed solve.
PartMap relax_part(const RelaxOptions& options, const RelaxPartInput& input,
                   const std::string& label, RelaxTrace* trace = nullptr);

/// File names used in messages.
struct RelaxFiles {
  std::string parts, embedding, source_skeleton, target_skeleton, match;
};

/// Builds the RelaxPartInput of every part (checks that parts, embedding, skeletons and meshes
/// agree: InvalidInputError naming the file otherwise; the parts are built on `threads`
/// threads, the error of the lowest part is reported).
std::vector<RelaxPartInput> prepare_relax(const Segmentation& seg, const Embedding& embedding,
                                          const Mesh& source, const Mesh& target,
                                          const Skeleton& source_skeleton,
                                          const Skeleton& target_skeleton,
                                          const SkeletonMatch& match, const RelaxFiles& files,
                                          int threads = 1);

/// All parts, in parallel over `options.threads` (largest first; a part running while a
/// thread is idle relaxes its two disks on two threads). The result does not depend on the
/// thread count.
PartMapSet run_relax(const RelaxOptions& options, const Segmentation& seg,
                     const Embedding& embedding, const Mesh& source, const Mesh& target,
                     const Skeleton& source_skeleton, const Skeleton& target_skeleton,
                     const SkeletonMatch& match, const RelaxFiles& files);

/// Mean of the values within [Q1 - 1.5 IQR, Q3 + 1.5 IQR] (quartiles by linear interpolation
/// of the sorted values); 1 for an empty input.
double interquartile_inlier_mean(std::vector<double> values);

}  // namespace xparam
