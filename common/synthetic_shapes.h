// Synthetic test shapes with known skeletons and known correspondence: a capsule (2 terminals),
// a star (k arms around one junction) and a quadruped (4 legs, neck+head, tail: 6 terminals).
//
// Each shape is the zero set of a smooth union of capsule distance functions ("bones"),
// polygonized by marching tetrahedra on a regular grid (Freudenthal split, so the result is a
// closed 2-manifold) and then isotropically remeshed (split / collapse / flip / tangential
// smoothing, every vertex re-projected onto the implicit surface; collapses and flips that would
// change the topology or fold a triangle are refused). The result is closed, manifold, genus 0,
// one component, outward oriented; the generators verify this and throw AlgorithmError if not.
//
// Limbs are skinned to their joints (smooth weights, see SyntheticShape::limb_weights), so
// pose_shape / pose_quadruped move the vertices of the same connectivity: vertex i of the rest
// shape corresponds to vertex i of every posed shape. transform_shape adds a similarity
// transform and an optional seeded permutation of vertices and faces, returning the permutation.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/mesh.h"

namespace xparam {

/// One capsule of the implicit model: the segment a-b swept by a ball of `radius`.
struct SyntheticBone {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  ///< start (at the limb's joint end)
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  ///< end (for a limb's last bone: its tip)
  double radius = 0;
  int limb = -1;  ///< index into SyntheticShape::tips, or -1 for the body / hub
};

/// A generated shape with its ground truth.
struct SyntheticShape {
  /// Closed, manifold, genus 0, one component, outward oriented. V #V by 3, F #F by 3.
  Mesh mesh;
  /// Per limb (terminal): the expected skeleton terminal position, i.e. the end of the limb's
  /// last bone (the centre of its round end cap, `radius` inside the surface).
  std::vector<Eigen::Vector3d> tips;
  /// Per limb: "end0","end1" (capsule), "arm0".. (star), "head","tail","front_left_foot",
  /// "front_right_foot","hind_left_foot","hind_right_foot" (quadruped).
  std::vector<std::string> tip_names;
  /// Per limb: the surface vertex at the extreme of the limb (farthest along its last bone).
  std::vector<int> tip_vertex;
  /// Per limb: the joint the limb rotates about when posed (inside the body).
  std::vector<Eigen::Vector3d> joints;
  /// #V list: the limb a vertex belongs to (index into tips), or -1 for the body / hub. A vertex
  /// belongs to limb l when limb_weights(i, l) >= 0.5 (it is the largest weight then).
  std::vector<int> vertex_limb;
  /// #V by #limbs skinning weights in [0,1], each row summing to at most 1 (the rest is the
  /// body's weight): 1 on the limb, 0 on the body away from it, smooth across the joint (a
  /// ramp along the limb axis where it leaves the body, a falloff away from the limb's tubes,
  /// a hand-over between neighbouring limbs, then diffused over the surface by about the limb
  /// radius so that posing does not fold the joints). For the capsule (no body) a band around
  /// the middle keeps weights below 1/2 for both ends and is labelled -1.
  Eigen::MatrixXd limb_weights;
  /// The capsules whose smooth union is the surface (the exact ground-truth skeleton geometry).
  std::vector<SyntheticBone> bones;
  /// Target edge length the mesh was generated with.
  double edge_length = 0;
};

/// Options common to every generator.
struct SyntheticMeshOptions {
  /// Target edge length (model units); smaller gives a finer mesh. Must be at most twice the
  /// smallest bone radius.
  double edge_length = 0.05;
  /// Radius of the smooth union (polynomial smooth minimum) at the joints.
  double blend = 0.06;
  /// Isotropic remeshing rounds after polygonization.
  int remesh_iterations = 8;
};

/// A capsule along X: two limbs "end0" (-X) and "end1" (+X) meeting at the origin, no body.
struct CapsuleOptions {
  double length = 2.0;  ///< distance between the two cap centres (total extent length + 2 radius)
  double radius = 0.3;
  SyntheticMeshOptions mesh{0.06, 0.0, 8};
};

/// A star: `arms` capsules from a spherical hub at the origin.
struct StarOptions {
  int arms = 3;             ///< at least 2
  double arm_length = 1.0;  ///< from the hub surface to the arm's cap centre
  double arm_radius = 0.15;
  double hub_radius = 0.35;
  /// true: arms in the XY plane at angles 2 pi i / arms from +X; false: spread over the sphere
  /// (Fibonacci directions).
  bool planar = true;
  SyntheticMeshOptions mesh{0.05, 0.06, 8};
};

/// Joint angles of the quadruped (radians). All rotations are about +Z (the body's side axis).
struct QuadrupedPose {
  /// front_left, front_right, hind_left, hind_right: rotation of the leg about its hip; 0 is
  /// straight down (-Y), positive swings the foot forward (+X).
  std::array<double, 4> leg_swing{{0, 0, 0, 0}};
  /// Elevation of the neck above +X (the head follows the neck rigidly; at the rest pose it is
  /// horizontal).
  double neck_angle = 0.6;
  /// Elevation of the tail above -X.
  double tail_angle = 0.35;
};

/// A quadruped: body along X (head at +X, tail at -X), up +Y, legs toward -Y, left +Z.
struct QuadrupedOptions {
  double body_length = 1.6;  ///< distance between the body's cap centres
  double body_radius = 0.35;
  double leg_spacing = 1.1;  ///< distance between front and hind hips along X
  double leg_length = 0.95;  ///< from the hip (inside the body) to the foot's cap centre
  double leg_radius = 0.1;
  double neck_length = 0.85;  ///< from the front body cap centre to the head's back
  double neck_radius = 0.13;
  double head_length = 0.3;  ///< between the head capsule's cap centres
  double head_radius = 0.2;
  /// Angle between the neck axis and the head axis (the head turns down by this much; with the
  /// default neck_angle the head is horizontal).
  double head_bend = 0.6;
  double tail_length = 0.9;  ///< from the rear body cap centre to the tail's cap centre
  double tail_radius = 0.07;
  QuadrupedPose pose;  ///< the pose the shape is generated in
  SyntheticMeshOptions mesh{0.05, 0.06, 8};
};

/// Limb order of make_quadruped: head, tail, front_left_foot, front_right_foot,
/// hind_left_foot, hind_right_foot.
constexpr int kQuadrupedLimbs = 6;

/// Generators. Throw InvalidInputError("make_<shape>", problem) for bad options and
/// AlgorithmError if the generated mesh is not a closed genus-0 manifold (should not happen).
/// Deterministic: the same options give the same mesh.
SyntheticShape make_capsule(const CapsuleOptions& options = CapsuleOptions());
SyntheticShape make_star(const StarOptions& options = StarOptions());
SyntheticShape make_quadruped(const QuadrupedOptions& options = QuadrupedOptions());

/// Linear blend skinning: vertex i moves to sum_l w_il (R_l (p_i - j_l) + j_l) + (1 - sum_l w_il)
/// p_i with R_l = limb_rotations[l] about joints[l]. Connectivity, labels and weights are kept;
/// tips and bones move with their limbs. limb_rotations: one per limb
/// (rotation matrices); throws InvalidInputError("pose_shape", ...) otherwise.
SyntheticShape pose_shape(const SyntheticShape& rest,
                          const std::vector<Eigen::Matrix3d>& limb_rotations);

/// Re-poses a quadruped made by make_quadruped(rest_options): every limb rotates about its
/// joint by the difference between new_pose and rest_options.pose. Vertex i <-> vertex i is the
/// ground-truth correspondence. Throws InvalidInputError("pose_quadruped", ...) if `rest` does
/// not have the quadruped's limbs.
SyntheticShape pose_quadruped(const SyntheticShape& rest, const QuadrupedOptions& rest_options,
                              const QuadrupedPose& new_pose);

/// A similarity transform p -> scale * rotation * p + translation, and an optional permutation.
struct ShapeTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< proper rotation (det +1)
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;  ///< > 0
  /// Shuffle vertices and faces (and rotate each face's corners cyclically, which keeps the
  /// orientation) with a generator seeded by `seed`.
  bool permute = false;
  std::uint64_t seed = 1;
};

struct TransformedShape {
  SyntheticShape shape;
  std::vector<int> vertex_from;  ///< #V: new vertex index -> old vertex index
  std::vector<int> face_from;    ///< #F: new face index -> old face index
};

/// Applies `transform` to the mesh and all ground truth (tips, joints, bones; tip_vertex,
/// vertex_limb and limb_weights follow the permutation). Throws InvalidInputError
/// ("transform_shape", ...) for a non-rotation or a non-positive scale.
TransformedShape transform_shape(const SyntheticShape& shape, const ShapeTransform& transform);

/// A uniformly distributed rotation, deterministic in `seed` (portable: no std distributions).
Eigen::Matrix3d random_rotation(std::uint64_t seed);

}  // namespace xparam
