#include "common/map_orientation.h"

#include <algorithm>

#include "common/parallel_for.h"

namespace xparam {

Eigen::MatrixXd face_unit_normals(const Mesh& mesh) {
  Eigen::MatrixXd n(mesh.num_faces(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d m = (b - a).cross(c - a);
    const double len = m.norm();
    n.row(f) = len > 0.0 ? Eigen::Vector3d(m / len) : Eigen::Vector3d::Zero();
  }
  return n;
}

bool image_triangle_flipped(const AabbTree& tree, const Eigen::MatrixXd& target_normals,
                            const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                            const Eigen::Vector3d& p2, int hint_face, int* centroid_face) {
  const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
  const Eigen::Vector3d c = (p0 + p1 + p2) / 3.0;
  const ClosestPoint cp = hint_face >= 0 ? tree.closest_point(c, hint_face) : tree.closest_point(c);
  if (centroid_face) *centroid_face = cp.face;
  if (cp.face < 0) return false;
  return n.dot(target_normals.row(cp.face).transpose()) < 0.0;
}

std::vector<char> flipped_image_faces(const Eigen::MatrixXi& source_faces,
                                      const std::vector<Eigen::Vector3d>& image,
                                      const std::vector<int>& image_face, const AabbTree& tree,
                                      const Eigen::MatrixXd& target_normals) {
  const int nf = static_cast<int>(source_faces.rows());
  std::vector<char> out(static_cast<size_t>(nf), 0);
  // Faces are independent: chunks on all cores (the flags do not depend on the thread count).
  parallel_for_chunks(nf, 2048, 0, [&](int begin, int end, int) {
    for (int f = begin; f < end; ++f) {
      const size_t a = static_cast<size_t>(source_faces(f, 0)),
                   b = static_cast<size_t>(source_faces(f, 1)),
                   c = static_cast<size_t>(source_faces(f, 2));
      if ((image[b] - image[a]).cross(image[c] - image[a]).squaredNorm() == 0.0) continue;
      out[static_cast<size_t>(f)] =
          image_triangle_flipped(tree, target_normals, image[a], image[b], image[c], image_face[a]);
    }
  });
  return out;
}

int count_flipped_images(const Eigen::MatrixXi& source_faces,
                         const std::vector<ClosestPoint>& images, const AabbTree& tree,
                         const Eigen::MatrixXd& target_normals, std::vector<char>* flags) {
  std::vector<Eigen::Vector3d> p(images.size());
  std::vector<int> f(images.size());
  for (size_t i = 0; i < images.size(); ++i) {
    p[i] = images[i].point;
    f[i] = images[i].face;
  }
  std::vector<char> fl = flipped_image_faces(source_faces, p, f, tree, target_normals);
  const int count = static_cast<int>(std::count(fl.begin(), fl.end(), 1));
  if (flags) flags->swap(fl);
  return count;
}

}  // namespace xparam
