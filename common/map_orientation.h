// Orientation of a surface map's image triangles: the flip test shared by xparam-evaluate
// (which reports flips) and the untangling step of xparam-reproject (which removes them).
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "common/aabb_tree.h"
#include "common/mesh.h"

namespace xparam {

/// Unit normals of the target faces (#F by 3; a zero row for a degenerate face).
Eigen::MatrixXd face_unit_normals(const Mesh& mesh);

/// True if the image triangle (p0, p1, p2) on the target is flipped: its normal points against
/// the normal of the target face closest to its centroid (`hint_face` seeds that query; -1 for
/// none). The centroid's face, not the corners' faces, is the reference: in creases the corners'
/// faces disagree with a correctly oriented image triangle. target_normals: #F(target) by 3 from
/// face_unit_normals. centroid_face, if given, receives that face (a good hint for the next test
/// of the triangle; the answer does not depend on the hint).
bool image_triangle_flipped(const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                            const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                            const Eigen::Vector3d& p2, int hint_face, int* centroid_face = nullptr);

/// Flags (one per source face, 1 = flipped) of the image of `source` under the vertex images
/// `image` (#Vs by 3, points on the target surface) with their target faces `image_face` (#Vs).
/// Image triangles of zero area are not flagged (evaluate counts them as degenerate).
std::vector<char> flipped_image_faces(const Eigen::MatrixXi& source_faces,
                                      const std::vector<Eigen::Vector3d>& image,
                                      const std::vector<int>& image_face, const AabbTree& tree,
                                      const Eigen::MatrixXd& target_normals);

/// The number of flipped image triangles (flipped_image_faces) of the map of the source faces
/// `source_faces` to `images` (one closest point on the target per source vertex); `flags`, if
/// given, receives the per-face flags.
int count_flipped_images(const Eigen::MatrixXi& source_faces,
                         const std::vector<ClosestPoint>& images, const AabbTree& tree,
                         const Eigen::MatrixXd& target_normals, std::vector<char>* flags = nullptr);

}  // namespace xparam
