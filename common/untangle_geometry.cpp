#include "common/untangle_geometry.h"

#include <algorithm>

namespace xparam {

std::vector<std::array<int, 3>> face_adjacency(const Eigen::MatrixXi& F) {
  const int nf = static_cast<int>(F.rows());
  std::vector<std::array<int, 3>> adj(static_cast<size_t>(nf), {-1, -1, -1});
  struct HalfEdge {
    int lo, hi, face, k;
  };
  std::vector<HalfEdge> he;
  he.reserve(static_cast<size_t>(3 * nf));
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      he.push_back({std::min(a, b), std::max(a, b), f, k});
    }
  std::sort(he.begin(), he.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.lo != y.lo ? x.lo < y.lo : x.hi != y.hi ? x.hi < y.hi : x.face < y.face;
  });
  for (size_t i = 0; i + 1 < he.size(); ++i) {
    // Only edges with exactly two faces get neighbours (the loaders refuse non-manifold meshes).
    if (he[i].lo != he[i + 1].lo || he[i].hi != he[i + 1].hi) continue;
    if (i + 2 < he.size() && he[i + 2].lo == he[i].lo && he[i + 2].hi == he[i].hi) continue;
    if (i > 0 && he[i - 1].lo == he[i].lo && he[i - 1].hi == he[i].hi) continue;
    adj[static_cast<size_t>(he[i].face)][static_cast<size_t>(he[i].k)] = he[i + 1].face;
    adj[static_cast<size_t>(he[i + 1].face)][static_cast<size_t>(he[i + 1].k)] = he[i].face;
  }
  return adj;
}

UntangleGeometry::UntangleGeometry(const Mesh& source, const Mesh& target)
    : weights(mean_value_weights(source.V, source.F)),
      source_faces(source.F, source.num_vertices()),
      target_faces(target.F, target.num_vertices()),
      target_adjacency(face_adjacency(target.F)),
      target_mean_edge(mean_edge_length(target)),
      source_vertices(source.num_vertices()),
      source_faces_count(source.num_faces()),
      target_faces_count(target.num_faces()) {
  normalize_rows(weights);
}

}  // namespace xparam
