// Vertex -> incident faces of a triangle mesh, in compressed rows.
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace xparam {

/// The faces around every vertex: face[offset[v] .. offset[v+1]-1], ascending face ids.
/// F: #F by 3 vertex indices in [0, nv) (not checked: callers hold validated meshes).
struct VertexFaces {
  std::vector<int> offset, face;
  VertexFaces(const Eigen::MatrixXi& F, int nv) : offset(static_cast<size_t>(nv) + 1, 0) {
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k) ++offset[static_cast<size_t>(F(f, k)) + 1];
    for (int v = 0; v < nv; ++v)
      offset[static_cast<size_t>(v) + 1] += offset[static_cast<size_t>(v)];
    face.resize(static_cast<size_t>(offset.back()));
    std::vector<int> at(offset.begin(), offset.end() - 1);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        face[static_cast<size_t>(at[static_cast<size_t>(F(f, k))]++)] = static_cast<int>(f);
  }
  /// Calls fn(face) for every face around v.
  template <class Fn>
  void each(int v, Fn fn) const {
    for (int i = offset[static_cast<size_t>(v)]; i < offset[static_cast<size_t>(v) + 1]; ++i)
      fn(face[static_cast<size_t>(i)]);
  }
};

}  // namespace xparam
