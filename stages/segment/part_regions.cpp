#include "stages/segment/part_regions.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <queue>

#include "common/errors.h"

namespace xparam {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Vector3d pos(const Mesh& m, int v) { return m.V.row(v).transpose(); }

// The face on the other side of the boundary half-edge a -> b of a part (the face holding b -> a).
int face_with_half_edge(const Mesh& m, const FaceGraph& g, int a, int b) {
  for (int f : g.vertex_faces[static_cast<size_t>(a)]) {
    const int k = corner_of(m, f, a);
    if (m.F(f, (k + 1) % 3) == b) return f;
  }
  return -1;
}

// Dijkstra over the edges of faces labelled `label`, from `seeds`, up to distance `limit`.
// Returns the distances of reached vertices (others +inf) in `dist` (which must be sized #V and
// filled with +inf; entries touched are listed in `touched`).
void band_dijkstra(const Mesh& m, const FaceGraph& g, const std::vector<int>& face_label, int label,
                   const std::vector<int>& seeds, double limit, std::vector<double>& dist,
                   std::vector<int>& touched) {
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  for (int s : seeds) {
    if (dist[static_cast<size_t>(s)] > 0) {
      if (dist[static_cast<size_t>(s)] == kInf) touched.push_back(s);
      dist[static_cast<size_t>(s)] = 0;
      q.push({0.0, s});
    }
  }
  while (!q.empty()) {
    auto [du, u] = q.top();
    q.pop();
    if (du > dist[static_cast<size_t>(u)]) continue;
    for (int f : g.vertex_faces[static_cast<size_t>(u)]) {
      if (face_label[static_cast<size_t>(f)] != label) continue;
      for (int k = 0; k < 3; ++k) {
        const int w = m.F(f, k);
        if (w == u) continue;
        const double nd = du + (pos(m, u) - pos(m, w)).norm();
        if (nd <= limit && nd < dist[static_cast<size_t>(w)]) {
          if (dist[static_cast<size_t>(w)] == kInf) touched.push_back(w);
          dist[static_cast<size_t>(w)] = nd;
          q.push({nd, w});
        }
      }
    }
  }
}

// Ring distance (edge hops inside faces labelled `label`) from seeds, up to `limit` hops.
void band_rings(const Mesh& m, const FaceGraph& g, const std::vector<int>& face_label, int label,
                const std::vector<int>& seeds, int limit, std::vector<int>& hop,
                std::vector<int>& touched) {
  std::vector<int> frontier;
  for (int s : seeds)
    if (hop[static_cast<size_t>(s)] != 0) {
      if (hop[static_cast<size_t>(s)] < 0) touched.push_back(s);
      hop[static_cast<size_t>(s)] = 0;
      frontier.push_back(s);
    }
  for (int r = 1; r <= limit && !frontier.empty(); ++r) {
    std::vector<int> next;
    for (int u : frontier)
      for (int f : g.vertex_faces[static_cast<size_t>(u)]) {
        if (face_label[static_cast<size_t>(f)] != label) continue;
        for (int k = 0; k < 3; ++k) {
          const int w = m.F(f, k);
          if (hop[static_cast<size_t>(w)] < 0) {
            hop[static_cast<size_t>(w)] = r;
            touched.push_back(w);
            next.push_back(w);
          }
        }
      }
    std::sort(next.begin(), next.end());
    frontier.swap(next);
  }
}

int boundary_edge_count(const FaceGraph& g, const std::vector<char>& in, int f) {
  int n = 0;
  for (int o : g.adj[static_cast<size_t>(f)])
    if (o < 0 || !in[static_cast<size_t>(o)]) ++n;
  return n;
}

// Adds every face around v to the set; returns how many were added.
int fill_around(const FaceGraph& g, std::vector<char>& in, int v) {
  int added = 0;
  for (int f : g.vertex_faces[static_cast<size_t>(v)])
    if (!in[static_cast<size_t>(f)]) {
      in[static_cast<size_t>(f)] = 1;
      ++added;
    }
  return added;
}

// If the set's faces form several fans around v, the faces of every gap but the largest (the
// faces to add so that v has a single fan).
std::vector<int> fan_gaps(const Mesh& m, const FaceGraph& g, const std::vector<char>& in, int v) {
  if (fan_count(m, g, in, v) < 2) return {};
  const auto& vf = g.vertex_faces[static_cast<size_t>(v)];
  const std::vector<int> ring = faces_around(m, g, v, vf.front());
  if (ring.size() != vf.size()) return {};  // mesh boundary at v: leave it
  // Rotate so the ring starts with a set face: gaps are then contiguous runs.
  size_t s0 = 0;
  while (s0 < ring.size() && !in[static_cast<size_t>(ring[s0])]) ++s0;
  if (s0 == ring.size()) return {};
  std::vector<std::vector<int>> gaps;
  for (size_t i = 0; i < ring.size(); ++i) {
    const int f = ring[(s0 + i) % ring.size()];
    if (in[static_cast<size_t>(f)]) {
      if (!gaps.empty() && !gaps.back().empty()) gaps.emplace_back();
    } else {
      if (gaps.empty()) gaps.emplace_back();
      gaps.back().push_back(f);
    }
  }
  if (!gaps.empty() && gaps.back().empty()) gaps.pop_back();
  if (gaps.size() < 2) return {};
  size_t keep = 0;
  for (size_t i = 1; i < gaps.size(); ++i)
    if (gaps[i].size() > gaps[keep].size()) keep = i;
  std::vector<int> fill;
  for (size_t i = 0; i < gaps.size(); ++i)
    if (i != keep) fill.insert(fill.end(), gaps[i].begin(), gaps[i].end());
  return fill;
}

}  // namespace

std::vector<int> label_vertices(const Mesh& mesh, const FaceGraph& g, const Skeleton& skeleton,
                                const SkeletonPieces& pieces, int smoothing_iterations) {
  const int nv = mesh.num_vertices();
  std::vector<double> t(static_cast<size_t>(nv), 0.0);
  std::vector<char> smooth(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v) {
    const SkeletonCoordinate& c = skeleton.vertex_coord[static_cast<size_t>(v)];
    t[static_cast<size_t>(v)] = c.t;
    smooth[static_cast<size_t>(v)] =
        static_cast<char>(!pieces.branch_cuts[static_cast<size_t>(c.branch)].empty());
  }
  std::vector<double> next = t;
  for (int it = 0; it < smoothing_iterations; ++it) {
    for (int v = 0; v < nv; ++v) {
      if (!smooth[static_cast<size_t>(v)]) continue;
      const int b = skeleton.vertex_coord[static_cast<size_t>(v)].branch;
      double sum = t[static_cast<size_t>(v)];
      int n = 1;
      for (int u : g.vertex_neighbors[static_cast<size_t>(v)])
        if (skeleton.vertex_coord[static_cast<size_t>(u)].branch == b) {
          sum += t[static_cast<size_t>(u)];
          ++n;
        }
      next[static_cast<size_t>(v)] = sum / n;
    }
    t.swap(next);
    for (int v = 0; v < nv; ++v)
      if (!smooth[static_cast<size_t>(v)]) next[static_cast<size_t>(v)] = t[static_cast<size_t>(v)];
  }
  std::vector<int> label(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v)
    label[static_cast<size_t>(v)] = pieces.piece(
        skeleton.vertex_coord[static_cast<size_t>(v)].branch, t[static_cast<size_t>(v)]);
  return label;
}

std::vector<int> label_faces(const Mesh& mesh, const FaceGraph& g,
                             const std::vector<int>& vertex_label, int labels,
                             LabelCleanup* cleanup) {
  const int nf = mesh.num_faces();
  std::vector<int> fl(static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f) {
    const int a = vertex_label[static_cast<size_t>(mesh.F(f, 0))];
    const int b = vertex_label[static_cast<size_t>(mesh.F(f, 1))];
    const int c = vertex_label[static_cast<size_t>(mesh.F(f, 2))];
    fl[static_cast<size_t>(f)] = (a == b || a == c) ? a : (b == c ? b : std::min({a, b, c}));
  }
  clean_face_labels(mesh, g, fl, labels, cleanup);
  return fl;
}

void clean_face_labels(const Mesh& mesh, const FaceGraph& g, std::vector<int>& fl, int labels,
                       LabelCleanup* cleanup) {
  const int nf = mesh.num_faces();
  LabelCleanup stats;
  for (int round = 0; round < 50; ++round) {
    bool changed = false;
    // 1. Keep the largest component of each label.
    std::vector<int> comp(static_cast<size_t>(nf), -1);
    std::vector<int> comp_size, comp_label;
    std::vector<int> stack;
    for (int f = 0; f < nf; ++f) {
      if (comp[static_cast<size_t>(f)] >= 0) continue;
      const int id = static_cast<int>(comp_size.size());
      const int l = fl[static_cast<size_t>(f)];
      comp_size.push_back(0);
      comp_label.push_back(l);
      comp[static_cast<size_t>(f)] = id;
      stack.assign(1, f);
      while (!stack.empty()) {
        const int x = stack.back();
        stack.pop_back();
        ++comp_size[static_cast<size_t>(id)];
        for (int y : g.adj[static_cast<size_t>(x)])
          if (y >= 0 && comp[static_cast<size_t>(y)] < 0 && fl[static_cast<size_t>(y)] == l) {
            comp[static_cast<size_t>(y)] = id;
            stack.push_back(y);
          }
      }
    }
    std::vector<int> best(static_cast<size_t>(labels), -1);
    for (size_t c = 0; c < comp_size.size(); ++c) {
      const int l = comp_label[c];
      if (l < 0 || l >= labels) continue;
      if (best[static_cast<size_t>(l)] < 0 ||
          comp_size[c] > comp_size[static_cast<size_t>(best[static_cast<size_t>(l)])])
        best[static_cast<size_t>(l)] = static_cast<int>(c);
    }
    // Islands: the neighbouring label sharing most edges, smallest islands first.
    std::vector<int> islands;
    for (size_t c = 0; c < comp_size.size(); ++c)
      if (best[static_cast<size_t>(comp_label[c])] != static_cast<int>(c))
        islands.push_back(static_cast<int>(c));
    std::stable_sort(islands.begin(), islands.end(), [&](int a, int b) {
      return comp_size[static_cast<size_t>(a)] < comp_size[static_cast<size_t>(b)];
    });
    if (!islands.empty()) {
      std::vector<std::vector<int>> members(comp_size.size());
      for (int f = 0; f < nf; ++f)
        members[static_cast<size_t>(comp[static_cast<size_t>(f)])].push_back(f);
      for (int c : islands) {
        std::map<int, int> votes;
        const int own = comp_label[static_cast<size_t>(c)];
        for (int f : members[static_cast<size_t>(c)])
          for (int y : g.adj[static_cast<size_t>(f)])
            if (y >= 0 && fl[static_cast<size_t>(y)] != own) ++votes[fl[static_cast<size_t>(y)]];
        if (votes.empty()) continue;
        int nl = votes.begin()->first, nvote = votes.begin()->second;
        for (const auto& [l, n] : votes)
          if (n > nvote) {
            nl = l;
            nvote = n;
          }
        for (int f : members[static_cast<size_t>(c)]) fl[static_cast<size_t>(f)] = nl;
        stats.islands += static_cast<int>(members[static_cast<size_t>(c)].size());
        changed = true;
      }
    }
    // 2. Teeth: a face whose two or three edge neighbours carry one other label takes it. All
    // are found on one snapshot and only those without a neighbouring tooth flip, so the result
    // does not depend on the face order, and every flip shortens the label boundary by at least
    // one edge (which bounds the number of rounds).
    std::vector<int> tooth(static_cast<size_t>(nf), -1);
    for (int f = 0; f < nf; ++f) {
      const auto& a = g.adj[static_cast<size_t>(f)];
      int l[3];
      for (int k = 0; k < 3; ++k)
        l[k] = a[static_cast<size_t>(k)] >= 0 ? fl[static_cast<size_t>(a[static_cast<size_t>(k)])]
                                              : -1;
      const int own = fl[static_cast<size_t>(f)];
      for (int k = 0; k < 3; ++k) {
        const int x = l[k];
        if (x >= 0 && x != own && (x == l[(k + 1) % 3] || x == l[(k + 2) % 3])) {
          tooth[static_cast<size_t>(f)] = x;
          break;
        }
      }
    }
    for (int f = 0; f < nf; ++f) {
      if (tooth[static_cast<size_t>(f)] < 0) continue;
      bool alone = true;
      for (int y : g.adj[static_cast<size_t>(f)])
        alone = alone && (y < 0 || tooth[static_cast<size_t>(y)] < 0);
      if (!alone) continue;
      fl[static_cast<size_t>(f)] = tooth[static_cast<size_t>(f)];
      ++stats.teeth;
      changed = true;
    }
    stats.rounds = round + 1;
    if (!changed) break;
  }
  if (cleanup) *cleanup = stats;
}

bool snap_seam_to_shortest_loop(const Mesh& mesh, const FaceGraph& g, std::vector<int>& fl, int a,
                                int b, double band, const std::vector<char>* locked,
                                double* loop_length, std::string* why) {
  const int nf = mesh.num_faces(), nv = mesh.num_vertices();
  auto fail = [&](const char* reason) {
    if (why) *why = reason;
    return false;
  };
  // Seam vertices.
  std::vector<int> seam;
  for (int v = 0; v < nv; ++v) {
    bool ha = false, hb = false;
    for (int f : g.vertex_faces[static_cast<size_t>(v)]) {
      ha = ha || fl[static_cast<size_t>(f)] == a;
      hb = hb || fl[static_cast<size_t>(f)] == b;
    }
    if (ha && hb) seam.push_back(v);
  }
  if (seam.size() < 3) return fail("seam too short");
  // Band: a- and b-faces whose vertices are within `band` of the seam.
  std::vector<double> dist(static_cast<size_t>(nv), kInf);
  std::vector<int> touched;
  std::vector<int> ab(static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f) {
    const int l = fl[static_cast<size_t>(f)];
    ab[static_cast<size_t>(f)] = (l == a || l == b) ? 0 : -1;
  }
  band_dijkstra(mesh, g, ab, 0, seam, band, dist, touched);
  std::vector<char> in_band(static_cast<size_t>(nf), 0);
  std::vector<int> local(static_cast<size_t>(nv), -1), global;
  for (int v : touched)
    for (int f : g.vertex_faces[static_cast<size_t>(v)]) {
      if (ab[static_cast<size_t>(f)] != 0 || in_band[static_cast<size_t>(f)]) continue;
      if (locked && (*locked)[static_cast<size_t>(f)]) continue;
      bool all = true, seam_face = false;
      for (int k = 0; k < 3; ++k) {
        const double d = dist[static_cast<size_t>(mesh.F(f, k))];
        all = all && d <= band;
        seam_face = seam_face || d == 0;
      }
      // Every face at the seam is in the band (so that the band holds every a-b adjacency,
      // however long the triangles), and faces within `band` of it.
      if (all || seam_face) in_band[static_cast<size_t>(f)] = 1;
    }
  std::vector<std::array<int, 3>> band_faces;
  for (int f = 0; f < nf; ++f)
    if (in_band[static_cast<size_t>(f)]) {
      std::array<int, 3> lf;
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.F(f, k);
        if (local[static_cast<size_t>(v)] < 0) {
          local[static_cast<size_t>(v)] = static_cast<int>(global.size());
          global.push_back(v);
        }
        lf[static_cast<size_t>(k)] = local[static_cast<size_t>(v)];
      }
      band_faces.push_back(lf);
    }
  const int m = static_cast<int>(global.size());
  if (m < 3) return fail("empty band");
  // A dual arc across the band: a shortest chain of band faces from one touching the a side to
  // one touching the b side. A closed walk in the band crosses it (uses one of its edges: the
  // a-side boundary edge of the first face, the shared edges, the b-side boundary edge of the
  // last face) an odd number of times exactly when it goes around the band an odd number of
  // times (intersection number mod 2 with an arc joining the two boundaries).
  auto side_edge = [&](int f, int label) {
    for (int k = 0; k < 3; ++k) {
      const int o = g.adj[static_cast<size_t>(f)][static_cast<size_t>(k)];
      if (o >= 0 && !in_band[static_cast<size_t>(o)] && fl[static_cast<size_t>(o)] == label)
        return k;
    }
    return -1;
  };
  std::vector<int> parent(static_cast<size_t>(nf), -2);
  std::vector<int> queue;
  for (int f = 0; f < nf; ++f)
    if (in_band[static_cast<size_t>(f)] && side_edge(f, a) >= 0) {
      parent[static_cast<size_t>(f)] = -1;
      queue.push_back(f);
    }
  int arc_end = -1;
  for (size_t qi = 0; qi < queue.size() && arc_end < 0; ++qi) {
    const int f = queue[qi];
    if (side_edge(f, b) >= 0) {
      arc_end = f;
      break;
    }
    for (int o : g.adj[static_cast<size_t>(f)])
      if (o >= 0 && in_band[static_cast<size_t>(o)] && parent[static_cast<size_t>(o)] == -2) {
        parent[static_cast<size_t>(o)] = f;
        queue.push_back(o);
      }
  }
  if (arc_end < 0) return fail("the band does not join the two parts");
  std::vector<std::pair<int, int>> crossing;
  auto edge_key = [&](int f, int k) {
    const int u = mesh.F(f, k), w = mesh.F(f, (k + 1) % 3);
    return std::make_pair(std::min(u, w), std::max(u, w));
  };
  crossing.push_back(edge_key(arc_end, side_edge(arc_end, b)));
  int arc_start = arc_end;
  for (int f = arc_end; parent[static_cast<size_t>(f)] >= 0; f = parent[static_cast<size_t>(f)]) {
    const int pf = parent[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k)
      if (g.adj[static_cast<size_t>(f)][static_cast<size_t>(k)] == pf)
        crossing.push_back(edge_key(f, k));
    arc_start = pf;
  }
  crossing.push_back(edge_key(arc_start, side_edge(arc_start, a)));
  std::sort(crossing.begin(), crossing.end());
  // Band edges (unique), weight = length, and whether they cross the arc.
  struct Edge {
    int to;
    double w;
    bool cross;
  };
  std::vector<std::vector<Edge>> adj(static_cast<size_t>(m));
  {
    std::vector<std::pair<int, int>> edges;
    for (const auto& lf : band_faces)
      for (int k = 0; k < 3; ++k) {
        const int u = lf[static_cast<size_t>(k)], w = lf[static_cast<size_t>((k + 1) % 3)];
        edges.push_back({std::min(u, w), std::max(u, w)});
      }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    for (const auto& [u, w] : edges) {
      const double len =
          (pos(mesh, global[static_cast<size_t>(u)]) - pos(mesh, global[static_cast<size_t>(w)]))
              .norm();
      const bool cross = std::binary_search(
          crossing.begin(), crossing.end(),
          std::make_pair(std::min(global[static_cast<size_t>(u)], global[static_cast<size_t>(w)]),
                         std::max(global[static_cast<size_t>(u)], global[static_cast<size_t>(w)])));
      adj[static_cast<size_t>(u)].push_back({w, len, cross});
      adj[static_cast<size_t>(w)].push_back({u, len, cross});
    }
  }
  // Sources: one end of each crossing edge (every odd loop passes through one).
  std::vector<int> sources;
  for (const auto& [u, w] : crossing) {
    (void)w;
    if (local[static_cast<size_t>(u)] >= 0) sources.push_back(local[static_cast<size_t>(u)]);
  }
  std::sort(sources.begin(), sources.end());
  sources.erase(std::unique(sources.begin(), sources.end()), sources.end());
  if (sources.empty()) return fail("no edge crosses the band");
  double best = kInf;
  std::vector<int> best_cycle;
  std::vector<double> d2(static_cast<size_t>(2 * m));
  std::vector<int> pred(static_cast<size_t>(2 * m));
  for (int s : sources) {
    std::fill(d2.begin(), d2.end(), kInf);
    std::fill(pred.begin(), pred.end(), -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
    d2[static_cast<size_t>(2 * s)] = 0;
    q.push({0.0, 2 * s});
    const int goal = 2 * s + 1;
    while (!q.empty()) {
      auto [du, x] = q.top();
      q.pop();
      if (du > d2[static_cast<size_t>(x)]) continue;
      if (x == goal || du >= best) break;
      const int u = x / 2, par = x % 2;
      for (const Edge& e : adj[static_cast<size_t>(u)]) {
        const int y = 2 * e.to + (e.cross ? 1 - par : par);
        const double nd = du + e.w;
        if (nd < d2[static_cast<size_t>(y)]) {
          d2[static_cast<size_t>(y)] = nd;
          pred[static_cast<size_t>(y)] = x;
          q.push({nd, y});
        }
      }
    }
    if (d2[static_cast<size_t>(goal)] < best) {
      best = d2[static_cast<size_t>(goal)];
      best_cycle.clear();
      for (int x = goal; x != 2 * s; x = pred[static_cast<size_t>(x)]) best_cycle.push_back(x / 2);
    }
  }
  if (best_cycle.size() < 3) return fail("no loop goes around the band");
  {
    std::vector<int> sorted = best_cycle;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
      return fail("the shortest loop is not simple");  // not simple
  }
  std::vector<std::pair<int, int>> cycle_edges;
  for (size_t i = 0; i < best_cycle.size(); ++i) {
    const int u = global[static_cast<size_t>(best_cycle[i])];
    const int w = global[static_cast<size_t>(best_cycle[(i + 1) % best_cycle.size()])];
    cycle_edges.push_back({std::min(u, w), std::max(u, w)});
  }
  std::sort(cycle_edges.begin(), cycle_edges.end());
  auto on_cycle = [&](int f, int k) {
    const int u = mesh.F(f, k), w = mesh.F(f, (k + 1) % 3);
    return std::binary_search(cycle_edges.begin(), cycle_edges.end(),
                              std::make_pair(std::min(u, w), std::max(u, w)));
  };
  // Flood from the a-faces outside the band through a- and b-faces, not across the loop.
  std::vector<char> reached(static_cast<size_t>(nf), 0);
  std::vector<int> stack;
  bool any_a = false, any_b = false;
  for (int f = 0; f < nf; ++f) {
    if (in_band[static_cast<size_t>(f)]) continue;
    if (fl[static_cast<size_t>(f)] == a) {
      reached[static_cast<size_t>(f)] = 1;
      stack.push_back(f);
      any_a = true;
    }
    any_b = any_b || fl[static_cast<size_t>(f)] == b;
  }
  if (!any_a || !any_b) return fail("a part lies entirely in the band");
  while (!stack.empty()) {
    const int f = stack.back();
    stack.pop_back();
    for (int k = 0; k < 3; ++k) {
      const int o = g.adj[static_cast<size_t>(f)][static_cast<size_t>(k)];
      if (o < 0 || reached[static_cast<size_t>(o)] || ab[static_cast<size_t>(o)] != 0 ||
          on_cycle(f, k))
        continue;
      if (!in_band[static_cast<size_t>(o)] && fl[static_cast<size_t>(o)] == b)
        return fail("the loop does not separate the parts");  // leaks
      reached[static_cast<size_t>(o)] = 1;
      stack.push_back(o);
    }
  }
  bool changed = false;
  for (int f = 0; f < nf; ++f) {
    if (!in_band[static_cast<size_t>(f)]) continue;
    const int l = reached[static_cast<size_t>(f)] ? a : b;
    if (fl[static_cast<size_t>(f)] != l) {
      fl[static_cast<size_t>(f)] = l;
      changed = true;
    }
  }
  if (loop_length) *loop_length = best;
  return changed;
}

std::vector<CutSeam> cut_seams(const Mesh& mesh, const FaceGraph& g,
                               const std::vector<int>& face_label,
                               const std::vector<std::array<int, 2>>& cut_parts) {
  std::vector<CutSeam> seams(cut_parts.size());
  const int nv = mesh.num_vertices();
  for (size_t c = 0; c < cut_parts.size(); ++c) {
    CutSeam& s = seams[c];
    for (int v = 0; v < nv; ++v) {
      bool a = false, b = false;
      for (int f : g.vertex_faces[static_cast<size_t>(v)]) {
        a = a || face_label[static_cast<size_t>(f)] == cut_parts[c][0];
        b = b || face_label[static_cast<size_t>(f)] == cut_parts[c][1];
      }
      if (a && b) s.vertices.push_back(v);
    }
    if (s.vertices.empty()) continue;
    for (int v : s.vertices) s.centroid += pos(mesh, v);
    s.centroid /= static_cast<double>(s.vertices.size());
    for (int v : s.vertices) s.radius += (pos(mesh, v) - s.centroid).norm();
    s.radius /= static_cast<double>(s.vertices.size());
  }
  return seams;
}

PartRegion grow_part(const Mesh& mesh, const FaceGraph& g, const std::vector<int>& face_label,
                     int part, const std::vector<std::array<int, 2>>& cut_parts,
                     const std::vector<CutSeam>& seams,
                     const std::vector<Eigen::Vector3d>& cut_points, const GrowOptions& options) {
  const int nf = mesh.num_faces(), nv = mesh.num_vertices();
  PartRegion r;
  std::vector<char> in(static_cast<size_t>(nf), 0);
  for (int f = 0; f < nf; ++f)
    if (face_label[static_cast<size_t>(f)] == part) {
      in[static_cast<size_t>(f)] = 1;
      r.core_faces.push_back(f);
    }
  // Cuts of this part: (cut, neighbour).
  std::vector<std::pair<int, int>> my_cuts;
  for (size_t c = 0; c < cut_parts.size(); ++c) {
    if (cut_parts[c][0] == part)
      my_cuts.push_back({static_cast<int>(c), cut_parts[c][1]});
    else if (cut_parts[c][1] == part)
      my_cuts.push_back({static_cast<int>(c), cut_parts[c][0]});
  }

  // Growing: into each neighbour across each cut.
  std::vector<double> dist(static_cast<size_t>(nv), kInf), other(static_cast<size_t>(nv), kInf);
  std::vector<int> hop(static_cast<size_t>(nv), -1);
  for (const auto& [c, nb] : my_cuts) {
    const double w = options.band_width[static_cast<size_t>(c)];
    std::vector<int> touched, touched_other, touched_hop;
    band_dijkstra(mesh, g, face_label, nb, seams[static_cast<size_t>(c)].vertices, w, dist,
                  touched);
    band_rings(mesh, g, face_label, nb, seams[static_cast<size_t>(c)].vertices, options.min_rings,
               hop, touched_hop);
    // The neighbour's other cuts: do not grow past the middle between two of its seams.
    for (size_t c2 = 0; c2 < cut_parts.size(); ++c2) {
      if (static_cast<int>(c2) == c) continue;
      if (cut_parts[c2][0] != nb && cut_parts[c2][1] != nb) continue;
      band_dijkstra(mesh, g, face_label, nb, seams[c2].vertices, w, other, touched_other);
    }
    auto ok = [&](int v) {
      const int h = hop[static_cast<size_t>(v)];
      if (h >= 0 && h <= options.min_rings) return true;
      const double d = dist[static_cast<size_t>(v)];
      return d <= w && d <= other[static_cast<size_t>(v)];
    };
    for (int v : touched_hop) {
      for (int f : g.vertex_faces[static_cast<size_t>(v)]) {
        if (face_label[static_cast<size_t>(f)] != nb || in[static_cast<size_t>(f)]) continue;
        if (ok(mesh.F(f, 0)) && ok(mesh.F(f, 1)) && ok(mesh.F(f, 2)))
          in[static_cast<size_t>(f)] = 1;
      }
    }
    for (int v : touched) {
      for (int f : g.vertex_faces[static_cast<size_t>(v)]) {
        if (face_label[static_cast<size_t>(f)] != nb || in[static_cast<size_t>(f)]) continue;
        if (ok(mesh.F(f, 0)) && ok(mesh.F(f, 1)) && ok(mesh.F(f, 2)))
          in[static_cast<size_t>(f)] = 1;
      }
    }
    for (int v : touched) dist[static_cast<size_t>(v)] = kInf;
    for (int v : touched_other) other[static_cast<size_t>(v)] = kInf;
    for (int v : touched_hop) hop[static_cast<size_t>(v)] = -1;
  }
  // The band's outer boundaries: snapped to a shortest loop nearby, like the seams, never giving
  // up the core or the first rings of the band.
  if (options.snap > 0) {
    std::vector<char> locked(static_cast<size_t>(nf), 0);
    for (int f = 0; f < nf; ++f)
      if (face_label[static_cast<size_t>(f)] == part) locked[static_cast<size_t>(f)] = 1;
    for (const auto& [c, nb] : my_cuts) {
      std::vector<int> seeds = seams[static_cast<size_t>(c)].vertices, touched_hop;
      band_rings(mesh, g, face_label, nb, seeds, options.min_rings, hop, touched_hop);
      for (int v : touched_hop)
        for (int f : g.vertex_faces[static_cast<size_t>(v)]) {
          if (face_label[static_cast<size_t>(f)] != nb || !in[static_cast<size_t>(f)]) continue;
          bool ring = true;
          for (int k = 0; k < 3; ++k) {
            const int h = hop[static_cast<size_t>(mesh.F(f, k))];
            ring = ring && h >= 0 && h <= options.min_rings;
          }
          if (ring) locked[static_cast<size_t>(f)] = 1;
        }
      for (int v : touched_hop) hop[static_cast<size_t>(v)] = -1;
    }
    for (const auto& [c, nb] : my_cuts) {
      // 0: the part as grown so far, 1: the rest of this neighbour, 2: everything else.
      std::vector<int> tmp(static_cast<size_t>(nf), 2);
      for (int f = 0; f < nf; ++f) {
        if (in[static_cast<size_t>(f)])
          tmp[static_cast<size_t>(f)] = 0;
        else if (face_label[static_cast<size_t>(f)] == nb)
          tmp[static_cast<size_t>(f)] = 1;
      }
      const double w = options.band_width[static_cast<size_t>(c)];
      if (snap_seam_to_shortest_loop(mesh, g, tmp, 0, 1, options.snap * w, &locked)) {
        ++r.snapped_bands;
        for (int f = 0; f < nf; ++f) in[static_cast<size_t>(f)] = tmp[static_cast<size_t>(f)] == 0;
      }
    }
  }

  // Refinement.
  std::vector<int> neighbours;
  for (const auto& mc : my_cuts) neighbours.push_back(mc.second);
  std::sort(neighbours.begin(), neighbours.end());
  neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
  r.refine_converged = false;
  for (int it = 0; it < options.max_refine_iterations; ++it) {
    r.refine_iterations = it + 1;
    bool changed = false;
    // (a) Holes: complement components that are not the far side of a cut are filled.
    {
      std::vector<char> out(static_cast<size_t>(nf));
      for (int f = 0; f < nf; ++f)
        out[static_cast<size_t>(f)] = static_cast<char>(!in[static_cast<size_t>(f)]);
      int ncomp = 0;
      const std::vector<int> comp = face_components(g, out, &ncomp);
      if (ncomp > 0) {
        std::vector<std::map<int, int>> count(static_cast<size_t>(ncomp));
        for (int f = 0; f < nf; ++f)
          if (comp[static_cast<size_t>(f)] >= 0)
            ++count[static_cast<size_t>(comp[static_cast<size_t>(f)])]
                   [face_label[static_cast<size_t>(f)]];
        std::vector<char> keep(static_cast<size_t>(ncomp), 0);
        for (int nb : neighbours) {
          int best = -1, best_n = 0;
          for (int c = 0; c < ncomp; ++c) {
            auto itc = count[static_cast<size_t>(c)].find(nb);
            const int n = itc == count[static_cast<size_t>(c)].end() ? 0 : itc->second;
            if (n > best_n) {
              best = c;
              best_n = n;
            }
          }
          if (best >= 0) keep[static_cast<size_t>(best)] = 1;
        }
        for (int f = 0; f < nf; ++f) {
          const int c = comp[static_cast<size_t>(f)];
          if (c >= 0 && !keep[static_cast<size_t>(c)]) {
            in[static_cast<size_t>(f)] = 1;
            ++r.filled_faces;
            changed = true;
          }
        }
      }
    }
    // (b) Triangles with two (or three) boundary edges, all decided on one snapshot.
    const std::vector<char> snap = in;
    std::vector<int> fan_tips;
    for (int f = 0; f < nf; ++f) {
      if (!snap[static_cast<size_t>(f)]) continue;
      const int nbnd = boundary_edge_count(g, snap, f);
      if (nbnd < 2) continue;
      if (face_label[static_cast<size_t>(f)] != part) {
        in[static_cast<size_t>(f)] = 0;  // a band triangle: still covered by its own part
        ++r.removed_triangles;
        changed = true;
        continue;
      }
      // A core triangle: complete the fan around its tip (the vertex between its boundary
      // edges) instead, so that it keeps an interior edge on each side.
      int tips[3], ntips = 0;
      for (int k = 0; k < 3; ++k) {
        const int o1 = g.adj[static_cast<size_t>(f)][static_cast<size_t>(k)];
        const int o0 = g.adj[static_cast<size_t>(f)][static_cast<size_t>((k + 2) % 3)];
        const bool b1 = o1 < 0 || !snap[static_cast<size_t>(o1)];
        const bool b0 = o0 < 0 || !snap[static_cast<size_t>(o0)];
        if (b0 && b1) tips[ntips++] = mesh.F(f, k);  // edges (k+2) and k meet at corner k
      }
      for (int i = 0; i < ntips; ++i) fan_tips.push_back(tips[i]);
    }
    for (int v : fan_tips) {
      const int added = fill_around(g, in, v);
      r.fan_triangles += added;
      changed = changed || added > 0;
    }
    if (changed) continue;  // re-check holes and ears before completing fans
    // (c) Vertices where the part touches itself: fill the smaller gaps of the fan (each vertex
    // decided on the same snapshot).
    const std::vector<char> snap2 = in;
    for (int v = 0; v < nv; ++v) {
      bool touches = false;
      for (int f : g.vertex_faces[static_cast<size_t>(v)])
        touches = touches || snap2[static_cast<size_t>(f)];
      if (!touches) continue;
      for (int f : fan_gaps(mesh, g, snap2, v))
        if (!in[static_cast<size_t>(f)]) {
          in[static_cast<size_t>(f)] = 1;
          ++r.fan_triangles;
          changed = true;
        }
    }
    if (!changed) {
      r.refine_converged = true;
      break;
    }
  }

  for (int f = 0; f < nf; ++f)
    if (in[static_cast<size_t>(f)]) r.faces.push_back(f);
  r.topology = face_set_topology(mesh, g, in);
  r.loops = boundary_loops(mesh, g, in);
  // Which cut each loop belongs to: the label most of the faces across it carry.
  r.loop_cut.assign(r.loops.size(), -1);
  std::vector<int> loop_votes(r.loops.size(), 0);
  for (size_t li = 0; li < r.loops.size(); ++li) {
    const auto& loop = r.loops[li];
    std::map<int, int> votes;
    double len = 0;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < loop.size(); ++i) {
      const int a = loop[i], b = loop[(i + 1) % loop.size()];
      const double l = (pos(mesh, a) - pos(mesh, b)).norm();
      len += l;
      centroid += 0.5 * l * (pos(mesh, a) + pos(mesh, b));
      const int o = face_with_half_edge(mesh, g, b, a);
      if (o >= 0) ++votes[face_label[static_cast<size_t>(o)]];
    }
    r.loop_length.push_back(len);
    r.loop_centroid.push_back(len > 0 ? Eigen::Vector3d(centroid / len) : pos(mesh, loop.front()));
    int q = -1, qn = 0;
    for (const auto& [l, n] : votes)
      if (n > qn) {
        q = l;
        qn = n;
      }
    double best_d = kInf;
    for (const auto& [c, nb] : my_cuts) {
      if (nb != q) continue;
      const double d = (cut_points[static_cast<size_t>(c)] - r.loop_centroid.back()).norm();
      if (d < best_d) {
        best_d = d;
        r.loop_cut[li] = c;
      }
    }
    loop_votes[li] = qn;
  }
  // Two loops claiming one cut: the one with more votes keeps it.
  for (size_t a = 0; a < r.loops.size(); ++a)
    for (size_t b = a + 1; b < r.loops.size(); ++b)
      if (r.loop_cut[a] >= 0 && r.loop_cut[a] == r.loop_cut[b]) {
        if (loop_votes[b] > loop_votes[a])
          r.loop_cut[a] = -1;
        else
          r.loop_cut[b] = -1;
      }
  return r;
}

}  // namespace xparam
