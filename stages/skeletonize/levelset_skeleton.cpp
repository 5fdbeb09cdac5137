#include "stages/skeletonize/levelset_skeleton.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <utility>
#include <vector>

#include "common/errors.h"

namespace xparam {
namespace {

constexpr const char* kWho = "compute_levelset_skeleton";
constexpr double kInf = std::numeric_limits<double>::infinity();
/// Upper bound on the number of (face, band) pieces (guards against a tiny band width).
constexpr std::int64_t kMaxPieces = 50'000'000;
/// Farthest-point samples whose largest distance the "centre" source minimises.
constexpr int kCentreSamples = 4;

/// Union-find that always keeps the smaller index as the root (deterministic).
class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(static_cast<size_t>(n)) {
    std::iota(parent_.begin(), parent_.end(), 0);
  }
  int find(int x) {
    while (parent_[static_cast<size_t>(x)] != x) {
      int& p = parent_[static_cast<size_t>(x)];
      p = parent_[static_cast<size_t>(p)];
      x = p;
    }
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b)
      parent_[static_cast<size_t>(b)] = a;
    else
      parent_[static_cast<size_t>(a)] = b;
  }

 private:
  std::vector<int> parent_;
};

/// Compressed adjacency lists.
struct Csr {
  std::vector<int> offset;  ///< n + 1
  std::vector<int> items;
  int begin(int i) const { return offset[static_cast<size_t>(i)]; }
  int end(int i) const { return offset[static_cast<size_t>(i) + 1]; }
  int at(int k) const { return items[static_cast<size_t>(k)]; }
  int degree(int i) const { return end(i) - begin(i); }
};

/// Builds a CSR from (i, item) pairs (bucketed by i, each row sorted ascending, duplicates
/// removed). O(n + pairs) plus the small per-row sorts.
Csr make_csr(int n, const std::vector<std::pair<int, int>>& pairs) {
  Csr csr;
  csr.offset.assign(static_cast<size_t>(n) + 1, 0);
  for (const auto& p : pairs) ++csr.offset[static_cast<size_t>(p.first) + 1];
  for (int i = 0; i < n; ++i)
    csr.offset[static_cast<size_t>(i) + 1] += csr.offset[static_cast<size_t>(i)];
  csr.items.resize(pairs.size());
  std::vector<int> fill(csr.offset.begin(), csr.offset.end() - 1);
  for (const auto& p : pairs)
    csr.items[static_cast<size_t>(fill[static_cast<size_t>(p.first)]++)] = p.second;
  // Sort and deduplicate each row, compacting in place.
  int write = 0;
  for (int i = 0; i < n; ++i) {
    const auto b = csr.items.begin() + csr.offset[static_cast<size_t>(i)];
    const auto e = csr.items.begin() + csr.offset[static_cast<size_t>(i) + 1];
    std::sort(b, e);
    const auto u = std::unique(b, e);
    csr.offset[static_cast<size_t>(i)] = write;
    for (auto it = b; it != u; ++it) csr.items[static_cast<size_t>(write++)] = *it;
  }
  csr.offset[static_cast<size_t>(n)] = write;
  csr.items.resize(static_cast<size_t>(write));
  return csr;
}

/// Mesh adjacency needed here.
struct Topology {
  std::vector<Eigen::Vector3d> points;    ///< vertex positions (contiguous copy of V)
  std::vector<std::array<int, 3>> faces;  ///< contiguous copy of F
  Csr vertex_faces;                       ///< vertex -> incident faces
  Csr vertex_vertices;                    ///< vertex -> neighbour vertices
  /// Pairs of faces sharing an edge (u, v): {u, v, face_a, face_b}. An edge with k > 2 faces
  /// (non-manifold) contributes the k - 1 consecutive pairs.
  std::vector<std::array<int, 4>> face_pairs;
  int num_edges = 0;
  bool closed = true;  ///< every edge has exactly two faces
};

Topology build_topology(const Mesh& mesh) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  Topology topo;
  topo.points.resize(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v) topo.points[static_cast<size_t>(v)] = mesh.V.row(v).transpose();
  topo.faces.resize(static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f)
    topo.faces[static_cast<size_t>(f)] = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
  std::vector<std::pair<int, int>> vf;  // (vertex, face)
  vf.reserve(static_cast<size_t>(nf) * 3);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) vf.emplace_back(mesh.F(f, k), f);
  topo.vertex_faces = make_csr(nv, vf);
  // Edges bucketed by their lower corner; each bucket holds (upper corner, face) sorted.
  std::vector<int> count(static_cast<size_t>(nv) + 1, 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      ++count[static_cast<size_t>(std::min(mesh.F(f, k), mesh.F(f, (k + 1) % 3))) + 1];
  for (int v = 0; v < nv; ++v) count[static_cast<size_t>(v) + 1] += count[static_cast<size_t>(v)];
  std::vector<std::pair<int, int>> bucket(static_cast<size_t>(count[static_cast<size_t>(nv)]));
  {
    std::vector<int> fill(count.begin(), count.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
        bucket[static_cast<size_t>(fill[static_cast<size_t>(std::min(a, b))]++)] = {std::max(a, b),
                                                                                    f};
      }
  }
  std::vector<std::pair<int, int>> vv;
  vv.reserve(bucket.size() * 2);
  for (int lo = 0; lo < nv; ++lo) {
    const auto b = bucket.begin() + count[static_cast<size_t>(lo)];
    const auto e = bucket.begin() + count[static_cast<size_t>(lo) + 1];
    std::sort(b, e);
    for (auto i = b; i != e;) {
      auto j = i + 1;
      while (j != e && j->first == i->first) ++j;
      ++topo.num_edges;
      if (j - i != 2) topo.closed = false;
      vv.emplace_back(lo, i->first);
      vv.emplace_back(i->first, lo);
      for (auto k = i + 1; k != j; ++k)
        topo.face_pairs.push_back({lo, i->first, (k - 1)->second, k->second});
      i = j;
    }
  }
  topo.vertex_vertices = make_csr(nv, vv);
  return topo;
}

/// Distance at C from the known corners A (value dA) and B (value dB) of a face by unfolding:
/// the virtual planar source S with |SA| = dA, |SB| = dB on the far side of AB from C; valid
/// when the segment SC crosses AB. Returns +inf when not valid. The result is clamped to be at
/// least max(dA, dB) (monotone: no spurious minimum at C in very obtuse faces).
double triangle_update(const Eigen::Vector3d& A, double dA, const Eigen::Vector3d& B, double dB,
                       const Eigen::Vector3d& C) {
  const Eigen::Vector3d e = B - A;
  const double c = e.norm();
  if (!(c > 0)) return kInf;
  const Eigen::Vector3d ex = e / c;
  const Eigen::Vector3d ac = C - A;
  const double cx = ac.dot(ex);
  const double cy = (ac - cx * ex).norm();
  if (!(cy > 0)) return kInf;
  if (std::abs(dA - dB) >= c) return kInf;
  const double sx = (dA * dA - dB * dB + c * c) / (2.0 * c);
  const double sy2 = dA * dA - sx * sx;
  if (sy2 < 0) return kInf;
  const double sy = -std::sqrt(sy2);
  const double t = -sy / (cy - sy);
  const double x = sx + t * (cx - sx);
  if (x < 0 || x > c) return kInf;
  const double dx = cx - sx, dy = cy - sy;
  return std::max(std::sqrt(dx * dx + dy * dy), std::max(dA, dB));
}

/// Fast marching from `source` (Kimmel & Sethian), O(V log V).
Eigen::VectorXd fast_marching(const Mesh& mesh, const Topology& topo, int source) {
  const int nv = mesh.num_vertices();
  Eigen::VectorXd dist = Eigen::VectorXd::Constant(nv, kInf);
  std::vector<char> known(static_cast<size_t>(nv), 0);
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
  dist(source) = 0;
  heap.push({0.0, source});
  while (!heap.empty()) {
    const auto [d, v] = heap.top();
    heap.pop();
    if (known[static_cast<size_t>(v)] || d > dist(v)) continue;
    known[static_cast<size_t>(v)] = 1;
    const Eigen::Vector3d& pv = topo.points[static_cast<size_t>(v)];
    for (int k = topo.vertex_faces.begin(v); k < topo.vertex_faces.end(v); ++k) {
      const std::array<int, 3>& face = topo.faces[static_cast<size_t>(topo.vertex_faces.at(k))];
      int others[2], n = 0;
      for (int c = 0; c < 3 && n < 2; ++c)
        if (face[static_cast<size_t>(c)] != v) others[n++] = face[static_cast<size_t>(c)];
      if (n != 2) continue;
      for (int i = 0; i < 2; ++i) {
        const int w = others[i], u = others[1 - i];
        if (known[static_cast<size_t>(w)]) continue;
        const Eigen::Vector3d& pw = topo.points[static_cast<size_t>(w)];
        double cand = d + (pw - pv).norm();
        if (known[static_cast<size_t>(u)])
          cand = std::min(cand,
                          triangle_update(pv, d, topo.points[static_cast<size_t>(u)], dist(u), pw));
        if (cand < dist(w)) {
          dist(w) = cand;
          heap.push({cand, w});
        }
      }
    }
  }
  return dist;
}

/// Index of the largest finite entry (smallest index on ties).
int argmax(const Eigen::VectorXd& x) {
  int best = 0;
  for (int i = 1; i < x.size(); ++i)
    if (x(i) > x(best)) best = i;
  return best;
}

void check_input(const Mesh& mesh, const LevelSetSkeletonOptions& o) {
  auto bad = [](const std::string& what) { throw InvalidInputError(kWho, what); };
  if (!(o.band_width >= 0) || !std::isfinite(o.band_width))
    bad("band_width must be a finite number >= 0");
  if (!(o.min_band_edges >= 0) || !std::isfinite(o.min_band_edges))
    bad("min_band_edges must be a finite number >= 0");
  if (!(o.band_width > 0) && !(o.min_band_edges > 0))
    bad("band_width and min_band_edges are both 0");
  if (o.source != "longest_limb" && o.source != "farthest" && o.source != "centre")
    bad("source must be \"longest_limb\", \"farthest\" or \"centre\", not \"" + o.source + "\"");
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  if (nv == 0 || nf == 0) bad("empty mesh");
  if (mesh.V.cols() != 3 || mesh.F.cols() != 3) bad("V and F must have 3 columns");
  if (o.source_vertex >= nv)
    bad("source_vertex " + std::to_string(o.source_vertex) + " is out of range (mesh has " +
        std::to_string(nv) + " vertices)");
  if (!mesh.V.allFinite()) bad("non-finite vertex coordinates");
  std::vector<char> used(static_cast<size_t>(nv), 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k);
      if (v < 0 || v >= nv) bad("face " + std::to_string(f) + " has a vertex index out of range");
      used[static_cast<size_t>(v)] = 1;
    }
  for (int v = 0; v < nv; ++v)
    if (!used[static_cast<size_t>(v)]) bad("vertex " + std::to_string(v) + " is in no face");
}

/// Area and first moment (area * centroid) of the part of face (p, f) where lo <= f <= hi.
void clip_face(const std::array<Eigen::Vector3d, 3>& p, const std::array<double, 3>& f, double lo,
               double hi, double& area, Eigen::Vector3d& moment) {
  std::array<Eigen::Vector3d, 8> P, Q;
  std::array<double, 8> fP{}, fQ{};
  int n = 3;
  for (int i = 0; i < 3; ++i) {
    P[static_cast<size_t>(i)] = p[static_cast<size_t>(i)];
    fP[static_cast<size_t>(i)] = f[static_cast<size_t>(i)];
  }
  // Keep the side where sign * (value - level) >= 0.
  auto clip = [&](double level, double sign) {
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1) % n;
      const double si = sign * (fP[static_cast<size_t>(i)] - level);
      const double sj = sign * (fP[static_cast<size_t>(j)] - level);
      if (si >= 0) {
        Q[static_cast<size_t>(m)] = P[static_cast<size_t>(i)];
        fQ[static_cast<size_t>(m++)] = fP[static_cast<size_t>(i)];
      }
      if ((si >= 0) != (sj >= 0)) {
        const double t = si / (si - sj);
        Q[static_cast<size_t>(m)] =
            P[static_cast<size_t>(i)] + t * (P[static_cast<size_t>(j)] - P[static_cast<size_t>(i)]);
        fQ[static_cast<size_t>(m++)] = level;
      }
    }
    n = m;
    std::swap(P, Q);
    std::swap(fP, fQ);
  };
  clip(lo, 1.0);
  if (n >= 3) clip(hi, -1.0);
  area = 0;
  moment.setZero();
  for (int i = 1; i + 1 < n; ++i) {
    const double a =
        0.5 * (P[static_cast<size_t>(i)] - P[0]).cross(P[static_cast<size_t>(i) + 1] - P[0]).norm();
    area += a;
    moment += a * (P[0] + P[static_cast<size_t>(i)] + P[static_cast<size_t>(i) + 1]) / 3.0;
  }
}

/// Per-diagram counters (merged into LevelSetSkeletonStats).
struct DiagramStats {
  int levels = 0;
  int band_regions = 0;
  int empty_regions = 0;
  int moved_vertices = 0;
  int root_merged = 0;
  int genus = 0;
  int cycles = 0;
};

/// The level-set diagram of f with level width h (steps 3-5 of the header). `source` is the
/// vertex where f = 0; with `merge_root` the chain of nodes from the source's node to the first
/// junction is merged into that junction.
RawSkeleton level_set_diagram(const Mesh& mesh, const Topology& topo, const Eigen::VectorXd& f,
                              double h, int source, bool merge_root, DiagramStats& stats) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  std::vector<int> vband(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v)
    vband[static_cast<size_t>(v)] = static_cast<int>(std::floor(f(v) / h));
  stats.levels = *std::max_element(vband.begin(), vband.end()) + 1;

  // --- band pieces of the faces and their connected regions ---------------------------------
  // Face t meets bands lo[t]..hi[t]; piece (t, b) has index offset[t] + b - lo[t].
  std::vector<int> face_lo(static_cast<size_t>(nf)), face_hi(static_cast<size_t>(nf));
  std::vector<int> offset(static_cast<size_t>(nf) + 1, 0);
  {
    std::int64_t total = 0;
    for (int t = 0; t < nf; ++t) {
      int lo = vband[static_cast<size_t>(mesh.F(t, 0))], hi = lo;
      for (int k = 1; k < 3; ++k) {
        lo = std::min(lo, vband[static_cast<size_t>(mesh.F(t, k))]);
        hi = std::max(hi, vband[static_cast<size_t>(mesh.F(t, k))]);
      }
      face_lo[static_cast<size_t>(t)] = lo;
      face_hi[static_cast<size_t>(t)] = hi;
      offset[static_cast<size_t>(t)] = static_cast<int>(std::min<std::int64_t>(total, kMaxPieces));
      total += hi - lo + 1;
      if (total > kMaxPieces)
        throw InvalidInputError(kWho, "level width " + std::to_string(h) +
                                          " is too small for this mesh (too many level pieces)");
    }
    offset[static_cast<size_t>(nf)] = static_cast<int>(total);
  }
  const int num_pieces = offset[static_cast<size_t>(nf)];
  auto piece = [&](int t, int b) {
    return offset[static_cast<size_t>(t)] + b - face_lo[static_cast<size_t>(t)];
  };
  UnionFind pieces_uf(num_pieces);
  for (const auto& fp : topo.face_pairs) {
    const int bu = vband[static_cast<size_t>(fp[0])], bw = vband[static_cast<size_t>(fp[1])];
    for (int b = std::min(bu, bw); b <= std::max(bu, bw); ++b)
      pieces_uf.unite(piece(fp[2], b), piece(fp[3], b));
  }
  // Regions numbered by their first piece.
  std::vector<int> piece_region(static_cast<size_t>(num_pieces), -1);
  std::vector<int> region_band;
  for (int t = 0; t < nf; ++t)
    for (int b = face_lo[static_cast<size_t>(t)]; b <= face_hi[static_cast<size_t>(t)]; ++b) {
      const int p = piece(t, b), r = pieces_uf.find(p);
      if (piece_region[static_cast<size_t>(r)] < 0) {
        piece_region[static_cast<size_t>(r)] = static_cast<int>(region_band.size());
        region_band.push_back(b);
      }
      piece_region[static_cast<size_t>(p)] = piece_region[static_cast<size_t>(r)];
    }
  const int num_regions = static_cast<int>(region_band.size());
  stats.band_regions = num_regions;

  // Region areas and moments; region adjacency across level lines.
  std::vector<double> region_area(static_cast<size_t>(num_regions), 0.0);
  std::vector<Eigen::Vector3d> region_moment(static_cast<size_t>(num_regions),
                                             Eigen::Vector3d::Zero());
  std::vector<std::pair<int, int>> region_pairs;
  for (int t = 0; t < nf; ++t) {
    const std::array<Eigen::Vector3d, 3> p{mesh.V.row(mesh.F(t, 0)).transpose(),
                                           mesh.V.row(mesh.F(t, 1)).transpose(),
                                           mesh.V.row(mesh.F(t, 2)).transpose()};
    const std::array<double, 3> fv{f(mesh.F(t, 0)), f(mesh.F(t, 1)), f(mesh.F(t, 2))};
    const int lo = face_lo[static_cast<size_t>(t)], hi = face_hi[static_cast<size_t>(t)];
    for (int b = lo; b <= hi; ++b) {
      const int r = piece_region[static_cast<size_t>(piece(t, b))];
      double a = 0;
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      if (lo == hi) {
        a = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
        m = a * (p[0] + p[1] + p[2]) / 3.0;
      } else {
        clip_face(p, fv, b * h, (b + 1) * h, a, m);
      }
      region_area[static_cast<size_t>(r)] += a;
      region_moment[static_cast<size_t>(r)] += m;
      if (b < hi) {
        const int r2 = piece_region[static_cast<size_t>(piece(t, b + 1))];
        region_pairs.emplace_back(r, r2);
        region_pairs.emplace_back(r2, r);
      }
    }
  }
  const Csr region_adj = make_csr(num_regions, region_pairs);
  const int region_edges = static_cast<int>(region_adj.items.size()) / 2;
  if (topo.closed) {
    const int chi = nv - topo.num_edges + nf;
    stats.genus = (2 - chi) / 2;
    if (stats.genus == 0 && region_edges != num_regions - 1)
      throw AlgorithmError(std::string(kWho) + ": the level-set diagram of a genus-0 mesh has " +
                           std::to_string(num_regions) + " regions but " +
                           std::to_string(region_edges) + " adjacencies (not a tree)");
  }

  // --- vertices -> regions; merge regions without vertices into a lower neighbour -------------
  std::vector<int> vertex_region(static_cast<size_t>(nv));
  std::vector<int> region_count(static_cast<size_t>(num_regions), 0);
  for (int v = 0; v < nv; ++v) {
    const int t = topo.vertex_faces.at(topo.vertex_faces.begin(v));
    const int r = piece_region[static_cast<size_t>(piece(t, vband[static_cast<size_t>(v)]))];
    vertex_region[static_cast<size_t>(v)] = r;
    ++region_count[static_cast<size_t>(r)];
  }
  UnionFind region_uf(num_regions);
  {
    std::vector<int> order(static_cast<size_t>(num_regions));
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return region_band[static_cast<size_t>(a)] < region_band[static_cast<size_t>(b)];
    });
    for (int r : order) {
      if (region_count[static_cast<size_t>(r)] > 0) continue;
      int target = -1;
      for (int k = region_adj.begin(r); k < region_adj.end(r) && target < 0; ++k)
        if (region_band[static_cast<size_t>(region_adj.at(k))] <
            region_band[static_cast<size_t>(r)])
          target = region_adj.at(k);
      if (target < 0 && region_adj.degree(r) > 0) target = region_adj.at(region_adj.begin(r));
      if (target < 0) throw AlgorithmError(std::string(kWho) + ": isolated empty level region");
      region_uf.unite(r, target);
      ++stats.empty_regions;
    }
  }
  // Nodes: region_uf roots, numbered by first region.
  std::vector<int> region_node(static_cast<size_t>(num_regions), -1);
  int num_nodes = 0;
  {
    std::vector<int> root_node(static_cast<size_t>(num_regions), -1);
    for (int r = 0; r < num_regions; ++r) {
      const int root = region_uf.find(r);
      if (root_node[static_cast<size_t>(root)] < 0)
        root_node[static_cast<size_t>(root)] = num_nodes++;
      region_node[static_cast<size_t>(r)] = root_node[static_cast<size_t>(root)];
    }
  }
  auto node_edges = [&]() {
    std::vector<std::pair<int, int>> pairs;
    for (int r = 0; r < num_regions; ++r)
      for (int k = region_adj.begin(r); k < region_adj.end(r); ++k) {
        const int a = region_node[static_cast<size_t>(r)];
        const int b = region_node[static_cast<size_t>(region_adj.at(k))];
        if (a != b) pairs.emplace_back(a, b);
      }
    return make_csr(num_nodes, pairs);
  };
  Csr node_adj = node_edges();
  std::vector<int> vertex_node(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v)
    vertex_node[static_cast<size_t>(v)] =
        region_node[static_cast<size_t>(vertex_region[static_cast<size_t>(v)])];

  // --- every node's vertex set edge-connected --------------------------------------------
  auto connect_vertex_sets = [&]() {
    std::vector<int> mark(static_cast<size_t>(nv), -1);
    std::vector<int> cluster_start, cluster_items;
    bool changed = true;
    while (changed) {
      changed = false;
      std::vector<std::vector<int>> members(static_cast<size_t>(num_nodes));
      for (int v = 0; v < nv; ++v)
        members[static_cast<size_t>(vertex_node[static_cast<size_t>(v)])].push_back(v);
      for (int n = 0; n < num_nodes; ++n) {
        std::vector<int>& verts = members[static_cast<size_t>(n)];
        if (verts.size() <= 1) continue;
        std::sort(verts.begin(), verts.end());
        // Clusters by BFS through edges inside the node, seeded in vertex order.
        cluster_start.clear();
        cluster_items.clear();
        for (int s : verts) {
          if (vertex_node[static_cast<size_t>(s)] != n || mark[static_cast<size_t>(s)] == n)
            continue;
          cluster_start.push_back(static_cast<int>(cluster_items.size()));
          mark[static_cast<size_t>(s)] = n;
          cluster_items.push_back(s);
          for (size_t q = static_cast<size_t>(cluster_start.back()); q < cluster_items.size();
               ++q) {
            const int v = cluster_items[q];
            for (int k = topo.vertex_vertices.begin(v); k < topo.vertex_vertices.end(v); ++k) {
              const int w = topo.vertex_vertices.at(k);
              if (vertex_node[static_cast<size_t>(w)] == n && mark[static_cast<size_t>(w)] != n) {
                mark[static_cast<size_t>(w)] = n;
                cluster_items.push_back(w);
              }
            }
          }
        }
        const int nc = static_cast<int>(cluster_start.size());
        if (nc <= 1) continue;
        cluster_start.push_back(static_cast<int>(cluster_items.size()));
        int keep = 0;
        for (int c = 1; c < nc; ++c)
          if (cluster_start[static_cast<size_t>(c) + 1] - cluster_start[static_cast<size_t>(c)] >
              cluster_start[static_cast<size_t>(keep) + 1] -
                  cluster_start[static_cast<size_t>(keep)])
            keep = c;
        for (int c = 0; c < nc; ++c) {
          if (c == keep) continue;
          // Target: the node this cluster touches through most mesh edges, preferring skeleton
          // neighbours of n, then the smaller id.
          std::vector<std::pair<int, int>> touch;  // (node, count)
          for (int q = cluster_start[static_cast<size_t>(c)];
               q < cluster_start[static_cast<size_t>(c) + 1]; ++q) {
            const int v = cluster_items[static_cast<size_t>(q)];
            for (int k = topo.vertex_vertices.begin(v); k < topo.vertex_vertices.end(v); ++k) {
              const int m = vertex_node[static_cast<size_t>(topo.vertex_vertices.at(k))];
              if (m == n) continue;
              auto it = std::find_if(touch.begin(), touch.end(),
                                     [m](const std::pair<int, int>& x) { return x.first == m; });
              if (it == touch.end())
                touch.emplace_back(m, 1);
              else
                ++it->second;
            }
          }
          if (touch.empty()) continue;  // cannot happen on a connected mesh
          auto is_neighbour = [&](int m) {
            return std::binary_search(node_adj.items.begin() + node_adj.begin(n),
                                      node_adj.items.begin() + node_adj.end(n), m);
          };
          std::pair<int, int> best = touch[0];
          for (const auto& x : touch) {
            const auto key = [&](const std::pair<int, int>& y) {
              return std::make_tuple(is_neighbour(y.first) ? 1 : 0, y.second, -y.first);
            };
            if (key(x) > key(best)) best = x;
          }
          for (int q = cluster_start[static_cast<size_t>(c)];
               q < cluster_start[static_cast<size_t>(c) + 1]; ++q) {
            const int v = cluster_items[static_cast<size_t>(q)];
            vertex_node[static_cast<size_t>(v)] = best.first;
            members[static_cast<size_t>(best.first)].push_back(v);
            ++stats.moved_vertices;
          }
          changed = true;
        }
      }
      std::fill(mark.begin(), mark.end(), -1);
    }
  };
  connect_vertex_sets();

  // --- centre source: merge the chain of growing discs into the first junction --------------
  if (merge_root && num_nodes > 1) {
    const int root = vertex_node[static_cast<size_t>(source)];
    if (node_adj.degree(root) == 1) {
      std::vector<int> chain{root};
      int prev = root, cur = node_adj.at(node_adj.begin(root));
      while (node_adj.degree(cur) == 2) {
        chain.push_back(cur);
        const int a = node_adj.at(node_adj.begin(cur)), b = node_adj.at(node_adj.begin(cur) + 1);
        const int next = a == prev ? b : a;
        prev = cur;
        cur = next;
      }
      if (node_adj.degree(cur) >= 3) {
        std::vector<int> relabel(static_cast<size_t>(num_nodes));
        std::iota(relabel.begin(), relabel.end(), 0);
        for (int c : chain) relabel[static_cast<size_t>(c)] = cur;
        for (auto& rn : region_node) rn = relabel[static_cast<size_t>(rn)];
        for (auto& vn : vertex_node) vn = relabel[static_cast<size_t>(vn)];
        stats.root_merged = static_cast<int>(chain.size());
        node_adj = node_edges();
        connect_vertex_sets();
      }
    }
  }

  // --- final numbering by (lowest band, smallest vertex) and positions ----------------------
  std::vector<int> node_band(static_cast<size_t>(num_nodes), std::numeric_limits<int>::max());
  std::vector<int> node_first(static_cast<size_t>(num_nodes), std::numeric_limits<int>::max());
  std::vector<double> node_area(static_cast<size_t>(num_nodes), 0.0);
  std::vector<Eigen::Vector3d> node_moment(static_cast<size_t>(num_nodes), Eigen::Vector3d::Zero());
  for (int r = 0; r < num_regions; ++r) {
    const int n = region_node[static_cast<size_t>(r)];
    node_band[static_cast<size_t>(n)] =
        std::min(node_band[static_cast<size_t>(n)], region_band[static_cast<size_t>(r)]);
    node_area[static_cast<size_t>(n)] += region_area[static_cast<size_t>(r)];
    node_moment[static_cast<size_t>(n)] += region_moment[static_cast<size_t>(r)];
  }
  std::vector<int> node_count(static_cast<size_t>(num_nodes), 0);
  std::vector<Eigen::Vector3d> node_vsum(static_cast<size_t>(num_nodes), Eigen::Vector3d::Zero());
  for (int v = 0; v < nv; ++v) {
    const int n = vertex_node[static_cast<size_t>(v)];
    node_first[static_cast<size_t>(n)] = std::min(node_first[static_cast<size_t>(n)], v);
    ++node_count[static_cast<size_t>(n)];
    node_vsum[static_cast<size_t>(n)] += mesh.V.row(v).transpose();
  }
  std::vector<int> order;
  for (int n = 0; n < num_nodes; ++n)
    if (node_count[static_cast<size_t>(n)] > 0) order.push_back(n);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return std::make_pair(node_band[static_cast<size_t>(a)], node_first[static_cast<size_t>(a)]) <
           std::make_pair(node_band[static_cast<size_t>(b)], node_first[static_cast<size_t>(b)]);
  });
  std::vector<int> new_id(static_cast<size_t>(num_nodes), -1);
  for (size_t i = 0; i < order.size(); ++i)
    new_id[static_cast<size_t>(order[i])] = static_cast<int>(i);
  // Nodes without vertices can only come from the root merge (none expected); their regions
  // were relabelled, so every region maps to a numbered node.
  RawSkeleton out;
  out.node_positions.reserve(order.size());
  for (int n : order) {
    const size_t i = static_cast<size_t>(n);
    out.node_positions.push_back(node_area[i] > 0 ? Eigen::Vector3d(node_moment[i] / node_area[i])
                                                  : Eigen::Vector3d(node_vsum[i] / node_count[i]));
  }
  std::vector<std::pair<int, int>> edges;
  for (int r = 0; r < num_regions; ++r)
    for (int k = region_adj.begin(r); k < region_adj.end(r); ++k) {
      const int a = new_id[static_cast<size_t>(region_node[static_cast<size_t>(r)])];
      const int b = new_id[static_cast<size_t>(region_node[static_cast<size_t>(region_adj.at(k))])];
      if (a < 0 || b < 0)
        throw AlgorithmError(std::string(kWho) + ": a level region lost its node");
      if (a < b) edges.emplace_back(a, b);
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  out.edges.reserve(edges.size());
  for (const auto& e : edges) out.edges.push_back({e.first, e.second});
  out.vertex_node.resize(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v)
    out.vertex_node[static_cast<size_t>(v)] =
        new_id[static_cast<size_t>(vertex_node[static_cast<size_t>(v)])];
  stats.cycles =
      static_cast<int>(out.edges.size()) - static_cast<int>(out.node_positions.size()) + 1;
  if (topo.closed && stats.genus == 0 && stats.cycles != 0)
    throw AlgorithmError(std::string(kWho) + ": the skeleton of a genus-0 mesh is not a tree (" +
                         std::to_string(out.node_positions.size()) + " nodes, " +
                         std::to_string(out.edges.size()) + " edges)");
  return out;
}

/// Polyline length of the branch from terminal node t to the first node of degree != 2.
double terminal_branch_length(const RawSkeleton& sk, const Csr& adj, int t) {
  double len = 0;
  int prev = t, cur = adj.at(adj.begin(t));
  len += (sk.node_positions[static_cast<size_t>(cur)] - sk.node_positions[static_cast<size_t>(t)])
             .norm();
  while (adj.degree(cur) == 2) {
    const int a = adj.at(adj.begin(cur)), b = adj.at(adj.begin(cur) + 1);
    const int next = a == prev ? b : a;
    len +=
        (sk.node_positions[static_cast<size_t>(next)] - sk.node_positions[static_cast<size_t>(cur)])
            .norm();
    prev = cur;
    cur = next;
  }
  return len;
}

/// The tip of the longest limb of `sk` (computed from f with source `source`): the terminal
/// with the longest branch (ties: lower node id), and in it the vertex of largest f (the source
/// itself if the terminal is the source's node). Returns `source` for a skeleton without
/// terminals.
int longest_limb_tip(const RawSkeleton& sk, const Eigen::VectorXd& f, int source) {
  const int n = static_cast<int>(sk.node_positions.size());
  std::vector<std::pair<int, int>> pairs;
  for (const auto& e : sk.edges) {
    pairs.emplace_back(e[0], e[1]);
    pairs.emplace_back(e[1], e[0]);
  }
  const Csr adj = make_csr(n, pairs);
  int best = -1;
  double best_len = -1;
  for (int t = 0; t < n; ++t) {
    if (adj.degree(t) != 1) continue;
    const double len = terminal_branch_length(sk, adj, t);
    if (len > best_len) {
      best_len = len;
      best = t;
    }
  }
  if (best < 0 || sk.vertex_node[static_cast<size_t>(source)] == best) return source;
  int tip = -1;
  for (int v = 0; v < static_cast<int>(sk.vertex_node.size()); ++v)
    if (sk.vertex_node[static_cast<size_t>(v)] == best && (tip < 0 || f(v) > f(tip))) tip = v;
  return tip;
}

}  // namespace

Eigen::VectorXd levelset_geodesic_distance(const Mesh& mesh, int source) {
  if (source < 0 || source >= mesh.num_vertices())
    throw InvalidInputError("levelset_geodesic_distance", "source vertex out of range");
  const Topology topo = build_topology(mesh);
  return fast_marching(mesh, topo, source);
}

RawSkeleton compute_levelset_skeleton(const Mesh& mesh, const LevelSetSkeletonOptions& options,
                                      LevelSetSkeletonStats* stats_out) {
  check_input(mesh, options);
  const int nv = mesh.num_vertices();
  const Topology topo = build_topology(mesh);

  // Level width.
  double edge_sum = 0;
  for (int v = 0; v < nv; ++v)
    for (int k = topo.vertex_vertices.begin(v); k < topo.vertex_vertices.end(v); ++k) {
      const int w = topo.vertex_vertices.at(k);
      if (w > v)
        edge_sum +=
            (topo.points[static_cast<size_t>(w)] - topo.points[static_cast<size_t>(v)]).norm();
    }
  const double mean_edge = topo.num_edges > 0 ? edge_sum / topo.num_edges : 0.0;
  const double h = std::max(options.band_width * std::sqrt(surface_area(mesh)),
                            options.min_band_edges * mean_edge);
  if (!(h > 0) || !std::isfinite(h))
    throw InvalidInputError(kWho, "degenerate mesh: zero level width");

  // Source and geodesic distance.
  const Eigen::VectorXd d0 = fast_marching(mesh, topo, std::max(options.source_vertex, 0));
  if (!d0.allFinite()) throw InvalidInputError(kWho, "the mesh has several connected components");
  int source = options.source_vertex;
  Eigen::VectorXd f;
  DiagramStats ds;
  RawSkeleton out;
  int pilot = -1;
  if (source >= 0) {
    f = d0;
    out = level_set_diagram(mesh, topo, f, h, source, false, ds);
  } else if (options.source == "farthest" || options.source == "longest_limb") {
    source = argmax(d0);
    f = fast_marching(mesh, topo, source);
    out = level_set_diagram(mesh, topo, f, h, source, false, ds);
    if (options.source == "longest_limb") {
      pilot = source;
      const int tip = longest_limb_tip(out, f, source);
      if (tip != source) {
        source = tip;
        f = fast_marching(mesh, topo, source);
        ds = DiagramStats();
        out = level_set_diagram(mesh, topo, f, h, source, false, ds);
      }
    }
  } else {
    // Farthest-point samples; the centre minimises the largest distance to them.
    std::vector<int> samples{argmax(d0)};
    Eigen::VectorXd nearest = Eigen::VectorXd::Constant(nv, kInf);
    Eigen::VectorXd ecc = Eigen::VectorXd::Zero(nv);
    for (int s = 0; s < kCentreSamples; ++s) {
      const Eigen::VectorXd dsamp = fast_marching(mesh, topo, samples.back());
      nearest = nearest.cwiseMin(dsamp);
      ecc = ecc.cwiseMax(dsamp);
      if (s + 1 < kCentreSamples) samples.push_back(argmax(nearest));
    }
    source = 0;
    for (int v = 1; v < nv; ++v)
      if (ecc(v) < ecc(source)) source = v;
    f = fast_marching(mesh, topo, source);
    out = level_set_diagram(mesh, topo, f, h, source, true, ds);
  }
  if (stats_out) {
    LevelSetSkeletonStats& st = *stats_out;
    st = LevelSetSkeletonStats();
    st.source_vertex = source;
    st.pilot_source_vertex = pilot;
    st.band_width = h;
    st.levels = ds.levels;
    st.max_distance = f.maxCoeff();
    st.band_regions = ds.band_regions;
    st.empty_regions = ds.empty_regions;
    st.moved_vertices = ds.moved_vertices;
    st.root_merged = ds.root_merged;
    st.genus = ds.genus;
    st.cycles = ds.cycles;
  }
  return out;
}

}  // namespace xparam
