#include "common/part_mesh.h"

#include <algorithm>
#include <array>
#include <utility>

#include "common/errors.h"

namespace xparam {

int PartMesh::local_vertex(int global) const {
  auto b = global_vertex.begin(), e = global_vertex.begin() + num_real_vertices;
  auto it = std::lower_bound(b, e, global);
  if (it == e || *it != global) return -1;
  return static_cast<int>(it - b);
}

PartMesh build_part_mesh(const Mesh& mesh, const PartSide& side, const std::string& file,
                         const std::string& where) {
  auto fail = [&](const std::string& problem) {
    throw InvalidInputError(file, where + ": " + problem);
  };
  PartMesh pm;
  const int nf = mesh.num_faces(), nv = mesh.num_vertices();
  if (side.faces.empty()) fail("has no faces");
  // Vertices of the part, ascending.
  std::vector<int> verts;
  verts.reserve(side.faces.size() * 3);
  for (int f : side.faces) {
    if (f < 0 || f >= nf) fail("face " + std::to_string(f) + " is out of range of the mesh");
    for (int k = 0; k < 3; ++k) verts.push_back(mesh.F(f, k));
  }
  std::sort(verts.begin(), verts.end());
  verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
  for (int v : verts)
    if (v < 0 || v >= nv) fail("a face references vertex " + std::to_string(v) + " out of range");
  pm.global_vertex = verts;
  pm.num_real_vertices = static_cast<int>(verts.size());
  pm.temporary_loop.assign(verts.size(), -1);

  // Directed edges of the part; a half-edge is on the boundary when its twin is missing.
  std::vector<std::pair<int, int>> half;
  half.reserve(side.faces.size() * 3);
  for (int f : side.faces)
    for (int k = 0; k < 3; ++k) half.emplace_back(mesh.F(f, k), mesh.F(f, (k + 1) % 3));
  std::sort(half.begin(), half.end());
  if (std::adjacent_find(half.begin(), half.end()) != half.end())
    fail("the faces are not a consistently oriented manifold (a directed edge occurs twice)");
  auto has = [&](int a, int b) {
    return std::binary_search(half.begin(), half.end(), std::make_pair(a, b));
  };
  std::vector<std::pair<int, int>> boundary;
  for (const auto& h : half)
    if (!has(h.second, h.first)) boundary.push_back(h);
  // Every listed loop must walk boundary half-edges; together they must cover all of them.
  std::vector<std::pair<int, int>> listed;
  std::vector<int> loop_vertices;
  int open = 0;
  for (size_t b = 0; b < side.boundaries.size(); ++b) {
    const auto& loop = side.boundaries[b].vertices;
    if (loop.size() < 3) fail("boundary loop " + std::to_string(b) + " has fewer than 3 vertices");
    for (size_t k = 0; k < loop.size(); ++k) {
      const int a = loop[k], c = loop[(k + 1) % loop.size()];
      if (!std::binary_search(boundary.begin(), boundary.end(), std::make_pair(a, c)))
        fail("boundary loop " + std::to_string(b) + " edge (" + std::to_string(a) + ", " +
             std::to_string(c) +
             ") is not a boundary edge of the part's faces in the part's orientation");
      listed.emplace_back(a, c);
      loop_vertices.push_back(a);
    }
    if (side.boundaries[b].open) {
      ++open;
      pm.open_loop = static_cast<int>(b);
    }
  }
  if (open != 1) fail("has " + std::to_string(open) + " open boundary loops (needs exactly 1)");
  std::sort(listed.begin(), listed.end());
  if (listed.size() != boundary.size())
    fail("its boundary loops list " + std::to_string(listed.size()) + " edges but the faces have " +
         std::to_string(boundary.size()) + " boundary edges");
  std::sort(loop_vertices.begin(), loop_vertices.end());
  auto dup = std::adjacent_find(loop_vertices.begin(), loop_vertices.end());
  if (dup != loop_vertices.end())
    fail("vertex " + std::to_string(*dup) +
         " lies on the boundary more than once (pinched boundary: not a disk)");

  // Local mesh: real vertices and faces, then one fan per closed loop.
  const int nloc_faces_real = static_cast<int>(side.faces.size());
  std::vector<Eigen::Vector3d> temp_pos;
  std::vector<std::array<int, 3>> fans;
  int next_local = pm.num_real_vertices;
  for (size_t b = 0; b < side.boundaries.size(); ++b) {
    if (side.boundaries[b].open) continue;
    const auto& loop = side.boundaries[b].vertices;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int v : loop) c += mesh.V.row(v).transpose();
    c /= static_cast<double>(loop.size());
    temp_pos.push_back(c);
    pm.global_vertex.push_back(-1);
    pm.temporary_loop.push_back(static_cast<int>(b));
    const int t = next_local++;
    // The part holds half-edge (a, c); the fan triangle holds its twin (c, a).
    for (size_t k = 0; k < loop.size(); ++k) {
      const int a = pm.local_vertex(loop[k]), cc = pm.local_vertex(loop[(k + 1) % loop.size()]);
      fans.push_back({cc, a, t});
    }
  }
  const int nloc = next_local;
  pm.mesh.V.resize(nloc, 3);
  for (int i = 0; i < pm.num_real_vertices; ++i)
    pm.mesh.V.row(i) = mesh.V.row(verts[static_cast<size_t>(i)]);
  for (size_t t = 0; t < temp_pos.size(); ++t)
    pm.mesh.V.row(pm.num_real_vertices + static_cast<int>(t)) = temp_pos[t].transpose();
  pm.mesh.F.resize(nloc_faces_real + static_cast<int>(fans.size()), 3);
  pm.num_real_faces = nloc_faces_real;
  pm.global_face.clear();
  for (int q = 0; q < nloc_faces_real; ++q) {
    const int f = side.faces[static_cast<size_t>(q)];
    for (int k = 0; k < 3; ++k) pm.mesh.F(q, k) = pm.local_vertex(mesh.F(f, k));
    pm.global_face.push_back(f);
  }
  for (size_t q = 0; q < fans.size(); ++q) {
    for (int k = 0; k < 3; ++k)
      pm.mesh.F(nloc_faces_real + static_cast<int>(q), k) = fans[q][static_cast<size_t>(k)];
    pm.global_face.push_back(-1);
  }
  for (int v : side.boundaries[static_cast<size_t>(pm.open_loop)].vertices)
    pm.circle.push_back(pm.local_vertex(v));

  // Disk check: V - E + F = 1 and every vertex connected (one component).
  std::vector<std::pair<int, int>> und;
  und.reserve(static_cast<size_t>(3 * pm.mesh.F.rows()));
  for (int f = 0; f < pm.mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = pm.mesh.F(f, k), b = pm.mesh.F(f, (k + 1) % 3);
      und.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(und.begin(), und.end());
  und.erase(std::unique(und.begin(), und.end()), und.end());
  const long chi =
      static_cast<long>(nloc) - static_cast<long>(und.size()) + static_cast<long>(pm.mesh.F.rows());
  // Components by union-find over edges.
  std::vector<int> parent(static_cast<size_t>(nloc));
  for (int i = 0; i < nloc; ++i) parent[static_cast<size_t>(i)] = i;
  auto root = [&](int x) {
    while (parent[static_cast<size_t>(x)] != x)
      x = parent[static_cast<size_t>(x)] =
          parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    return x;
  };
  int components = nloc;
  for (const auto& e : und) {
    const int a = root(e.first), b = root(e.second);
    if (a != b) {
      parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
      --components;
    }
  }
  if (components != 1) fail("is not connected (" + std::to_string(components) + " components)");
  if (chi != 1)
    fail("is not a disk after closing its " + std::to_string(side.boundaries.size() - 1) +
         " closed loops (Euler characteristic " + std::to_string(chi) + ", needs 1)");
  return pm;
}

}  // namespace xparam
