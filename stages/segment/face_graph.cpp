#include "stages/segment/face_graph.h"

#include <algorithm>
#include <string>
#include <tuple>

#include "common/errors.h"

namespace xparam {

FaceGraph build_face_graph(const Mesh& mesh) {
  const int nf = mesh.num_faces(), nv = mesh.num_vertices();
  FaceGraph g;
  g.adj.assign(static_cast<size_t>(nf), {-1, -1, -1});
  g.vertex_faces.assign(static_cast<size_t>(nv), {});
  g.vertex_neighbors.assign(static_cast<size_t>(nv), {});
  // (lo, hi, face, corner): one entry per half-edge, grouped by undirected edge.
  std::vector<std::tuple<int, int, int, int>> he;
  he.reserve(static_cast<size_t>(3 * nf));
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      he.emplace_back(std::min(a, b), std::max(a, b), f, k);
      g.vertex_faces[static_cast<size_t>(a)].push_back(f);
      g.vertex_neighbors[static_cast<size_t>(a)].push_back(b);
      g.vertex_neighbors[static_cast<size_t>(b)].push_back(a);
    }
  std::sort(he.begin(), he.end());
  for (size_t i = 0; i < he.size();) {
    size_t j = i;
    while (j < he.size() && std::get<0>(he[j]) == std::get<0>(he[i]) &&
           std::get<1>(he[j]) == std::get<1>(he[i]))
      ++j;
    const std::string edge =
        "(" + std::to_string(std::get<0>(he[i])) + ", " + std::to_string(std::get<1>(he[i])) + ")";
    if (j - i > 2)
      throw AlgorithmError("build_face_graph: edge " + edge + " is shared by more than two faces");
    if (j - i == 2) {
      const auto [lo, hi, f0, k0] = he[i];
      const auto [lo1, hi1, f1, k1] = he[i + 1];
      (void)lo;
      (void)hi;
      (void)lo1;
      (void)hi1;
      if (mesh.F(f0, k0) == mesh.F(f1, k1))
        throw AlgorithmError("build_face_graph: edge " + edge +
                             " is used twice in the same direction (inconsistent orientation)");
      g.adj[static_cast<size_t>(f0)][static_cast<size_t>(k0)] = f1;
      g.adj[static_cast<size_t>(f1)][static_cast<size_t>(k1)] = f0;
    }
    i = j;
  }
  for (auto& l : g.vertex_faces) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
  }
  for (auto& l : g.vertex_neighbors) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
  }
  return g;
}

int corner_of(const Mesh& mesh, int f, int v) {
  for (int k = 0; k < 3; ++k)
    if (mesh.F(f, k) == v) return k;
  return -1;
}

int next_face_around(const Mesh& mesh, const FaceGraph& g, int f, int v) {
  const int k = corner_of(mesh, f, v);
  if (k < 0) return -1;
  // Edge (k+2) runs from F(f,k+2) to v; the face across it continues the turn around v.
  return g.adj[static_cast<size_t>(f)][static_cast<size_t>((k + 2) % 3)];
}

std::vector<int> faces_around(const Mesh& mesh, const FaceGraph& g, int v, int start) {
  std::vector<int> out;
  int f = start;
  const size_t cap = g.vertex_faces[static_cast<size_t>(v)].size();
  while (f >= 0 && out.size() <= cap) {
    out.push_back(f);
    f = next_face_around(mesh, g, f, v);
    if (f == start) break;
  }
  if (out.size() > cap) out.resize(cap);
  return out;
}

std::vector<int> face_components(const FaceGraph& g, const std::vector<char>& in, int* count) {
  const int nf = static_cast<int>(g.adj.size());
  std::vector<int> comp(static_cast<size_t>(nf), -1);
  int n = 0;
  std::vector<int> stack;
  for (int f = 0; f < nf; ++f) {
    if (!in[static_cast<size_t>(f)] || comp[static_cast<size_t>(f)] >= 0) continue;
    comp[static_cast<size_t>(f)] = n;
    stack.assign(1, f);
    while (!stack.empty()) {
      const int x = stack.back();
      stack.pop_back();
      for (int y : g.adj[static_cast<size_t>(x)])
        if (y >= 0 && in[static_cast<size_t>(y)] && comp[static_cast<size_t>(y)] < 0) {
          comp[static_cast<size_t>(y)] = n;
          stack.push_back(y);
        }
    }
    ++n;
  }
  if (count) *count = n;
  return comp;
}

namespace {

bool is_boundary_edge(const FaceGraph& g, const std::vector<char>& in, int f, int k) {
  const int o = g.adj[static_cast<size_t>(f)][static_cast<size_t>(k)];
  return o < 0 || !in[static_cast<size_t>(o)];
}

}  // namespace

std::vector<std::vector<int>> boundary_loops(const Mesh& mesh, const FaceGraph& g,
                                             const std::vector<char>& in) {
  const int nf = mesh.num_faces();
  // Visited boundary half-edges, indexed 3 f + k.
  std::vector<char> used(static_cast<size_t>(3 * nf), 0);
  std::vector<std::vector<int>> loops;
  for (int f0 = 0; f0 < nf; ++f0) {
    if (!in[static_cast<size_t>(f0)]) continue;
    for (int k0 = 0; k0 < 3; ++k0) {
      if (!is_boundary_edge(g, in, f0, k0) || used[static_cast<size_t>(3 * f0 + k0)]) continue;
      std::vector<int> loop;
      int f = f0, k = k0;
      while (!used[static_cast<size_t>(3 * f + k)]) {
        used[static_cast<size_t>(3 * f + k)] = 1;
        loop.push_back(mesh.F(f, k));
        // Half-edge (a -> v) in face f; find the next boundary half-edge leaving v by turning
        // around v inside the fan.
        const int v = mesh.F(f, (k + 1) % 3);
        int cf = f, ck = (k + 1) % 3;  // candidate: edge ck of cf leaves v
        for (size_t guard = 0; guard <= g.vertex_faces[static_cast<size_t>(v)].size(); ++guard) {
          if (is_boundary_edge(g, in, cf, ck)) break;
          // Cross edge ck (v -> w) to the face that holds (w -> v), whose edge leaving v is the
          // one after it.
          const int nf2 = g.adj[static_cast<size_t>(cf)][static_cast<size_t>(ck)];
          const int kk = corner_of(mesh, nf2, v);
          cf = nf2;
          ck = kk;
        }
        f = cf;
        k = ck;
      }
      auto it = std::min_element(loop.begin(), loop.end());
      std::rotate(loop.begin(), it, loop.end());
      loops.push_back(std::move(loop));
    }
  }
  std::sort(loops.begin(), loops.end());
  return loops;
}

int fan_count(const Mesh& mesh, const FaceGraph& g, const std::vector<char>& in, int v) {
  int starts = 0, any = 0;
  for (int f : g.vertex_faces[static_cast<size_t>(v)]) {
    if (!in[static_cast<size_t>(f)]) continue;
    any = 1;
    // f starts a fan if the face before it around v is not in the set.
    const int k = corner_of(mesh, f, v);
    const int prev = g.adj[static_cast<size_t>(f)][static_cast<size_t>(k)];
    if (prev < 0 || !in[static_cast<size_t>(prev)]) ++starts;
  }
  if (!any) return 0;
  return std::max(starts, 1);
}

FaceSetTopology face_set_topology(const Mesh& mesh, const FaceGraph& g,
                                  const std::vector<char>& in) {
  FaceSetTopology t;
  const int nf = mesh.num_faces();
  int boundary_half_edges = 0;
  std::vector<char> vin(static_cast<size_t>(mesh.num_vertices()), 0);
  for (int f = 0; f < nf; ++f) {
    if (!in[static_cast<size_t>(f)]) continue;
    ++t.faces;
    for (int k = 0; k < 3; ++k) {
      vin[static_cast<size_t>(mesh.F(f, k))] = 1;
      if (is_boundary_edge(g, in, f, k)) ++boundary_half_edges;
    }
  }
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (!vin[static_cast<size_t>(v)]) continue;
    ++t.vertices;
    if (fan_count(mesh, g, in, v) > 1) ++t.nonmanifold_vertices;
  }
  t.edges = (3 * t.faces + boundary_half_edges) / 2;
  t.euler = t.vertices - t.edges + t.faces;
  face_components(g, in, &t.components);
  t.boundaries = static_cast<int>(boundary_loops(mesh, g, in).size());
  t.genus = (2 * t.components - t.euler - t.boundaries) / 2;
  return t;
}

}  // namespace xparam
