#include "common/mesh.h"

#include <string>

#include "common/errors.h"

namespace xparam {

TriMesh to_openmesh(const Mesh& mesh) {
  TriMesh tm;
  tm.reserve(mesh.V.rows(), mesh.F.rows() * 3 / 2, mesh.F.rows());
  std::vector<TriMesh::VertexHandle> vh(static_cast<size_t>(mesh.V.rows()));
  for (int i = 0; i < mesh.V.rows(); ++i)
    vh[static_cast<size_t>(i)] =
        tm.add_vertex(TriMesh::Point(mesh.V(i, 0), mesh.V(i, 1), mesh.V(i, 2)));
  for (int f = 0; f < mesh.F.rows(); ++f) {
    auto fh =
        tm.add_face(vh[static_cast<size_t>(mesh.F(f, 0))], vh[static_cast<size_t>(mesh.F(f, 1))],
                    vh[static_cast<size_t>(mesh.F(f, 2))]);
    if (!fh.is_valid() || fh.idx() != f)
      throw AlgorithmError("to_openmesh: face " + std::to_string(f) +
                           " could not be added (non-manifold or inconsistently oriented)");
  }
  return tm;
}

Mesh from_openmesh(const TriMesh& tm) {
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(tm.n_vertices()), 3);
  m.F.resize(static_cast<Eigen::Index>(tm.n_faces()), 3);
  for (auto v : tm.vertices()) {
    const auto& p = tm.point(v);
    m.V.row(v.idx()) << p[0], p[1], p[2];
  }
  for (auto f : tm.faces()) {
    int k = 0;
    for (auto v : tm.fv_range(f)) m.F(f.idx(), k++) = v.idx();
  }
  return m;
}

double surface_area(const Mesh& m) {
  double a = 0;
  for (int f = 0; f < m.F.rows(); ++f) {
    Eigen::Vector3d p0 = m.V.row(m.F(f, 0)), p1 = m.V.row(m.F(f, 1)), p2 = m.V.row(m.F(f, 2));
    a += 0.5 * (p1 - p0).cross(p2 - p0).norm();
  }
  return a;
}

double mean_edge_length(const Mesh& m) {
  double sum = 0;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) sum += (m.V.row(m.F(f, k)) - m.V.row(m.F(f, (k + 1) % 3))).norm();
  return m.num_faces() > 0 ? sum / (3.0 * m.num_faces()) : 0.0;
}

double bbox_diagonal(const Mesh& m) {
  if (m.V.rows() == 0) return 0;
  return (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm();
}

double signed_volume(const Mesh& m) {
  double v = 0;
  for (int f = 0; f < m.F.rows(); ++f) {
    Eigen::Vector3d p0 = m.V.row(m.F(f, 0)), p1 = m.V.row(m.F(f, 1)), p2 = m.V.row(m.F(f, 2));
    v += p0.dot(p1.cross(p2)) / 6.0;
  }
  return v;
}

}  // namespace xparam
