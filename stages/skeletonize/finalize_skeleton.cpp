#include "stages/skeletonize/finalize_skeleton.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>

#include "common/cotangent_laplacian.h"
#include "common/errors.h"
#include "common/log.h"
#include "stages/skeletonize/mesh_bvh.h"

namespace xparam {
namespace {

using Vec3 = Eigen::Vector3d;

// Surface adjacency in compressed form: neighbours of v are nbr[off[v] .. off[v+1]).
struct Adjacency {
  std::vector<int> off, nbr;
};

Adjacency mesh_adjacency(const Mesh& mesh) {
  const int nv = mesh.num_vertices();
  std::vector<std::vector<int>> a(static_cast<size_t>(nv));
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int u = mesh.F(f, k), w = mesh.F(f, (k + 1) % 3);
      a[static_cast<size_t>(u)].push_back(w);
      a[static_cast<size_t>(w)].push_back(u);
    }
  Adjacency adj;
  adj.off.push_back(0);
  for (auto& l : a) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
    adj.nbr.insert(adj.nbr.end(), l.begin(), l.end());
    adj.off.push_back(static_cast<int>(adj.nbr.size()));
  }
  return adj;
}

void insert_sorted(std::vector<int>& v, int x) {
  auto it = std::lower_bound(v.begin(), v.end(), x);
  if (it == v.end() || *it != x) v.insert(it, x);
}
void erase_sorted(std::vector<int>& v, int x) {
  auto it = std::lower_bound(v.begin(), v.end(), x);
  if (it != v.end() && *it == x) v.erase(it);
}

// The editable skeleton graph over the raw node ids.
struct Graph {
  std::vector<Vec3> pos;
  std::vector<std::vector<int>> adj;  // sorted
  std::vector<char> alive;
  std::vector<int> vnode;  // per surface vertex

  int num_alive() const { return static_cast<int>(std::count(alive.begin(), alive.end(), 1)); }
  void add_edge(int a, int b) {
    if (a == b) return;
    insert_sorted(adj[static_cast<size_t>(a)], b);
    insert_sorted(adj[static_cast<size_t>(b)], a);
  }
  void remove_edge(int a, int b) {
    erase_sorted(adj[static_cast<size_t>(a)], b);
    erase_sorted(adj[static_cast<size_t>(b)], a);
  }
  void kill(int n) {
    for (int m : std::vector<int>(adj[static_cast<size_t>(n)])) remove_edge(n, m);
    alive[static_cast<size_t>(n)] = 0;
  }
  // Merges node n into m (its vertices and edges); n disappears.
  void contract(int n, int m) {
    for (int x : std::vector<int>(adj[static_cast<size_t>(n)]))
      if (x != m) add_edge(m, x);
    kill(n);
    for (auto& v : vnode)
      if (v == n) v = m;
  }
  std::vector<int> counts() const {
    std::vector<int> c(pos.size(), 0);
    for (int v : vnode) ++c[static_cast<size_t>(v)];
    return c;
  }
};

// A compacted Skeleton view of the graph with the map back to graph ids.
struct View {
  Skeleton s;
  std::vector<int> to_graph, from_graph;
};

View make_view(const Graph& g) {
  View v;
  v.from_graph.assign(g.pos.size(), -1);
  for (size_t i = 0; i < g.pos.size(); ++i)
    if (g.alive[i]) {
      v.from_graph[i] = static_cast<int>(v.to_graph.size());
      v.to_graph.push_back(static_cast<int>(i));
    }
  for (size_t k = 0; k < v.to_graph.size(); ++k) {
    SkeletonNode n;
    n.id = static_cast<int>(k);
    n.position = g.pos[static_cast<size_t>(v.to_graph[k])];
    v.s.nodes.push_back(n);
  }
  for (size_t i = 0; i < g.pos.size(); ++i)
    if (g.alive[i])
      for (int j : g.adj[i])
        if (static_cast<int>(i) < j)
          v.s.edges.push_back({v.from_graph[i], v.from_graph[static_cast<size_t>(j)]});
  for (size_t vi = 0; vi < g.vnode.size(); ++vi)
    v.s.nodes[static_cast<size_t>(v.from_graph[static_cast<size_t>(g.vnode[vi])])]
        .vertices.push_back(static_cast<int>(vi));
  rebuild_skeleton_topology(v.s);
  return v;
}

// Connected components of the alive graph nodes (label per node, -1 dead).
std::vector<int> components(const Graph& g, int* count) {
  std::vector<int> comp(g.pos.size(), -1);
  int c = 0;
  for (size_t s = 0; s < g.pos.size(); ++s) {
    if (!g.alive[s] || comp[s] >= 0) continue;
    std::vector<int> stack{static_cast<int>(s)};
    comp[s] = c;
    while (!stack.empty()) {
      int u = stack.back();
      stack.pop_back();
      for (int w : g.adj[static_cast<size_t>(u)])
        if (comp[static_cast<size_t>(w)] < 0) {
          comp[static_cast<size_t>(w)] = c;
          stack.push_back(w);
        }
    }
    ++c;
  }
  *count = c;
  return comp;
}

// Joins the components: repeatedly links the component of the lowest node to the closest node
// of another component.
void connect_components(Graph& g) {
  while (true) {
    int nc;
    std::vector<int> comp = components(g, &nc);
    if (nc <= 1) return;
    double best = std::numeric_limits<double>::infinity();
    int ba = -1, bb = -1;
    for (size_t a = 0; a < g.pos.size(); ++a) {
      if (!g.alive[a] || comp[a] != 0) continue;
      for (size_t b = 0; b < g.pos.size(); ++b) {
        if (!g.alive[b] || comp[b] == 0) continue;
        const double d = (g.pos[a] - g.pos[b]).squaredNorm();
        if (d < best) {
          best = d;
          ba = static_cast<int>(a);
          bb = static_cast<int>(b);
        }
      }
    }
    g.add_edge(ba, bb);
  }
}

// Keeps a spanning tree plus at most `genus` extra edges (shortest first). Returns the number
// of edges removed.
int limit_cycles(Graph& g, int genus) {
  struct E {
    double len;
    int a, b;
  };
  std::vector<E> edges;
  for (size_t a = 0; a < g.pos.size(); ++a)
    if (g.alive[a])
      for (int b : g.adj[a])
        if (static_cast<int>(a) < b)
          edges.push_back(
              {(g.pos[a] - g.pos[static_cast<size_t>(b)]).norm(), static_cast<int>(a), b});
  const int alive = g.num_alive();
  const int cycles = static_cast<int>(edges.size()) - alive + 1;
  if (cycles <= genus) return 0;
  std::sort(edges.begin(), edges.end(), [](const E& x, const E& y) {
    return std::tie(x.len, x.a, x.b) < std::tie(y.len, y.a, y.b);
  });
  std::vector<int> uf(g.pos.size());
  std::iota(uf.begin(), uf.end(), 0);
  std::function<int(int)> find = [&](int x) {
    while (uf[static_cast<size_t>(x)] != x)
      x = uf[static_cast<size_t>(x)] = uf[static_cast<size_t>(uf[static_cast<size_t>(x)])];
    return x;
  };
  std::vector<E> extra;
  for (const E& e : edges) {
    int ra = find(e.a), rb = find(e.b);
    if (ra != rb)
      uf[static_cast<size_t>(ra)] = rb;
    else
      extra.push_back(e);
  }
  int removed = 0;
  for (size_t i = static_cast<size_t>(std::max(genus, 0)); i < extra.size(); ++i) {
    g.remove_edge(extra[i].a, extra[i].b);
    ++removed;
  }
  return removed;
}

// Removes nodes that own no surface vertex: terminals and isolated nodes are dropped, chain
// nodes spliced out, junctions merged into their nearest neighbour. Returns the count.
int remove_empty_nodes(Graph& g) {
  int removed = 0;
  bool changed = true;
  while (changed) {
    changed = false;
    std::vector<int> cnt = g.counts();
    for (size_t n = 0; n < g.pos.size(); ++n) {
      if (!g.alive[n] || cnt[n] > 0) continue;
      if (g.num_alive() <= 1) return removed;
      const std::vector<int> nb = g.adj[n];
      if (nb.size() <= 1) {
        g.kill(static_cast<int>(n));
      } else if (nb.size() == 2) {
        g.kill(static_cast<int>(n));
        g.add_edge(nb[0], nb[1]);
      } else {
        int best = nb[0];
        for (int m : nb)
          if ((g.pos[static_cast<size_t>(m)] - g.pos[n]).squaredNorm() <
              (g.pos[static_cast<size_t>(best)] - g.pos[n]).squaredNorm())
            best = m;
        g.pos[static_cast<size_t>(best)] = g.pos[n];
        g.contract(static_cast<int>(n), best);
      }
      ++removed;
      changed = true;
    }
  }
  return removed;
}

class Finalizer {
 public:
  Finalizer(const Mesh& mesh, const FinalizeOptions& opt)
      : mesh_(mesh), opt_(opt), bvh_(mesh.V, mesh.F), adj_(mesh_adjacency(mesh)) {
    area_ = mixed_voronoi_areas(mesh.V, mesh.F);
    const double mean_area = area_.size() > 0 ? area_.mean() : 1.0;
    for (Eigen::Index i = 0; i < area_.size(); ++i)
      if (!(area_[i] > 1e-12 * mean_area)) area_[i] = 1e-12 * mean_area;
    double total = 0;
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        total += (mesh.V.row(mesh.F(f, k)) - mesh.V.row(mesh.F(f, (k + 1) % 3))).norm();
    margin_ = mesh.num_faces() > 0 ? 0.05 * total / (3.0 * mesh.num_faces()) : 0.0;
    // Area-weighted vertex normals (outward for an outward-oriented mesh).
    normal_ = Eigen::MatrixXd::Zero(mesh.num_vertices(), 3);
    for (int f = 0; f < mesh.num_faces(); ++f) {
      const Vec3 a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                 c = mesh.V.row(mesh.F(f, 2));
      const Vec3 n = (b - a).cross(c - a);
      for (int k = 0; k < 3; ++k) normal_.row(mesh.F(f, k)) += n.transpose();
    }
    for (Eigen::Index v = 0; v < normal_.rows(); ++v) {
      const double l = normal_.row(v).norm();
      if (l > 0) normal_.row(v) /= l;
    }
  }

  // Inside and not within a small fraction of an edge length of the surface (a point on the
  // surface has an ambiguous ray parity).
  bool inside(const Vec3& p) const {
    return bvh_.contains(p) && bvh_.squared_distance(p) > margin_ * margin_;
  }
  double surface_distance(const Vec3& p) const { return std::sqrt(bvh_.squared_distance(p)); }

  // Places every alive node (see FinalizeOptions::centring). Nodes outside the surface are
  // moved inside: across the closest surface point to the middle of the chord behind it (the
  // smallest move; the contracted curve can cut through thin concave parts), else to the
  // centroid of their vertices, else just inside the closest surface point. Returns the number
  // of nodes moved in; *failed receives those for which every candidate was outside.
  int centre(Graph& g, int* failed) const {
    std::vector<Vec3> sum(g.pos.size(), Vec3::Zero());
    std::vector<double> w(g.pos.size(), 0.0);
    for (size_t v = 0; v < g.vnode.size(); ++v) {
      const double a = area_[static_cast<Eigen::Index>(v)];
      sum[static_cast<size_t>(g.vnode[v])] +=
          a * mesh_.V.row(static_cast<Eigen::Index>(v)).transpose();
      w[static_cast<size_t>(g.vnode[v])] += a;
    }
    int moved = 0;
    *failed = 0;
    for (size_t n = 0; n < g.pos.size(); ++n) {
      if (!g.alive[n]) continue;
      const Vec3 raw = g.pos[n];
      const bool raw_in = inside(raw);
      if (opt_.centring == "centroid" && w[n] > 0) {
        const Vec3 c = sum[n] / w[n];
        if (inside(c) && (!raw_in || surface_distance(c) >= 0.5 * surface_distance(raw))) {
          g.pos[n] = c;
          continue;
        }
      }
      if (raw_in) continue;
      ++moved;
      if (chord_middle(raw, &g.pos[n])) continue;
      if (w[n] > 0 && inside(sum[n] / w[n])) {
        g.pos[n] = sum[n] / w[n];
        continue;
      }
      if (!step_inside(w[n] > 0 ? Vec3(sum[n] / w[n]) : raw, &g.pos[n])) ++*failed;
    }
    return moved;
  }

  // The middle of the chord entered through the surface point closest to p (outside).
  bool chord_middle(const Vec3& p, Vec3* out) const {
    Vec3 q;
    bvh_.squared_distance(p, &q);
    Vec3 dir = q - p;
    if (!(dir.norm() > 0)) return false;
    dir.normalize();
    const double s1 = bvh_.first_hit(p, dir, 0.0);
    if (!std::isfinite(s1)) return false;
    const double s2 = bvh_.first_hit(p, dir, s1 * (1 + 1e-9) + margin_ * 1e-3);
    if (!std::isfinite(s2)) return false;
    const Vec3 mid = p + 0.5 * (s1 + s2) * dir;
    if (!inside(mid)) return false;
    *out = mid;
    return true;
  }

  // A point just inside the surface point closest to p, along the inward face normal.
  bool step_inside(const Vec3& p, Vec3* out) const {
    Vec3 q;
    int f = -1;
    bvh_.squared_distance(p, &q, &f);
    if (f < 0) return false;
    const Vec3 a = mesh_.V.row(mesh_.F(f, 0)), b = mesh_.V.row(mesh_.F(f, 1)),
               c = mesh_.V.row(mesh_.F(f, 2));
    Vec3 nrm = (b - a).cross(c - a);
    const double scale = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()});
    if (!(nrm.norm() > 0)) return false;
    nrm.normalize();
    for (double s : {2.0, 1.0, 0.5, 0.25, 0.1, 0.03}) {
      const Vec3 x = q - s * scale * nrm;
      if (inside(x)) {
        *out = x;
        return true;
      }
    }
    return false;
  }

  // Prunes the one most spurious terminal branch, if any. Returns true if it pruned.
  bool prune_one(Graph& g) const {
    View v = make_view(g);
    const Skeleton& s = v.s;
    const std::vector<int> deg = s.degrees();
    const int nv = mesh_.num_vertices();
    const double min_vertices =
        std::max<double>(opt_.prune_min_vertices, opt_.prune_vertex_fraction * nv);
    // Inscribed radius (distance to the surface) of every node.
    std::vector<double> inscribed(s.nodes.size());
    for (size_t n = 0; n < s.nodes.size(); ++n)
      inscribed[n] = surface_distance(s.nodes[n].position);
    std::vector<char> on_branch(s.nodes.size(), 0);
    int best = -1;
    double best_score = std::numeric_limits<double>::infinity();
    for (const SkeletonBranch& b : s.branches) {
      const int a = b.nodes.front(), z = b.nodes.back();
      const int da = deg[static_cast<size_t>(a)], dz = deg[static_cast<size_t>(z)];
      int junction, terminal;
      if (da == 1 && dz >= 3) {
        junction = z;
        terminal = a;
      } else if (dz == 1 && da >= 3) {
        junction = a;
        terminal = z;
      } else {
        continue;
      }
      const double r = std::max(inscribed[static_cast<size_t>(junction)], 1e-300);
      int count = 0;
      for (int n : b.nodes)
        if (n != junction)
          count += static_cast<int>(s.nodes[static_cast<size_t>(n)].vertices.size());
      // How far the terminal sticks out of the rest of the skeleton: its distance to the
      // nearest node off its branch (or the junction) relative to that node's inscribed radius.
      for (int n : b.nodes) on_branch[static_cast<size_t>(n)] = 1;
      on_branch[static_cast<size_t>(junction)] = 0;
      const Vec3& tp = s.nodes[static_cast<size_t>(terminal)].position;
      double protrusion = std::numeric_limits<double>::infinity();
      for (size_t n = 0; n < s.nodes.size(); ++n) {
        if (on_branch[n]) continue;
        protrusion = std::min(protrusion,
                              (s.nodes[n].position - tp).norm() / std::max(inscribed[n], 1e-300));
      }
      for (int n : b.nodes) on_branch[static_cast<size_t>(n)] = 0;
      // Slenderness: length over the branch's typical thickness (median node radius, the mean
      // distance of a node to its vertices). A bump is about as long as it is thick.
      std::vector<double> radii;
      for (int n : b.nodes) {
        if (n == junction) continue;
        const SkeletonNode& sn = s.nodes[static_cast<size_t>(n)];
        double sum = 0;
        for (int v : sn.vertices) sum += (mesh_.V.row(v).transpose() - sn.position).norm();
        if (!sn.vertices.empty()) radii.push_back(sum / static_cast<double>(sn.vertices.size()));
      }
      double thickness = 0;
      if (!radii.empty()) {
        std::nth_element(radii.begin(), radii.begin() + radii.size() / 2, radii.end());
        thickness = radii[radii.size() / 2];
      }
      const double slender = thickness > 0 ? b.length / thickness : 0.0;
      // Normalised so that below 1 is spurious.
      const double score =
          std::min({b.length / r / opt_.prune_length_ratio, protrusion / opt_.prune_length_ratio,
                    opt_.prune_min_slenderness > 0 ? slender / opt_.prune_min_slenderness
                                                   : std::numeric_limits<double>::infinity()});
      const bool spurious = score < 1.0 || count < min_vertices;
      if (!spurious) continue;
      // The fewest vertices first among tiny ones, then the least protruding.
      const double key = count < min_vertices ? -1.0 / (1.0 + count) : score;
      if (key < best_score) {
        best_score = key;
        best = b.id;
      }
    }
    if (best < 0) return false;
    const SkeletonBranch& b = s.branches[static_cast<size_t>(best)];
    const int junction =
        deg[static_cast<size_t>(b.nodes.front())] == 1 ? b.nodes.back() : b.nodes.front();
    const int gj = v.to_graph[static_cast<size_t>(junction)];
    for (int n : b.nodes) {
      if (n == junction) continue;
      const int gn = v.to_graph[static_cast<size_t>(n)];
      for (auto& x : g.vnode)
        if (x == gn) x = gj;
      g.kill(gn);
    }
    return true;
  }

  // Assigns every vertex a branch (junction vertices go to the incident branch whose first
  // segment points most towards them), then relabels stray pieces so every branch region is
  // connected. Updates g.vnode for relabelled vertices. Returns the number relabelled.
  int assign_branches(Graph& g, const View& v, std::vector<int>& vbranch) const {
    const Skeleton& s = v.s;
    const int nv = mesh_.num_vertices();
    // node -> (branch, index) for non-junctions; junction -> list of (branch, neighbour).
    std::vector<int> node_branch(s.nodes.size(), -1);
    std::vector<std::vector<std::pair<int, int>>> junction_arms(s.nodes.size());
    for (const SkeletonBranch& b : s.branches) {
      for (size_t k = 0; k < b.nodes.size(); ++k) {
        const int n = b.nodes[k];
        if (node_branch[static_cast<size_t>(n)] < 0) node_branch[static_cast<size_t>(n)] = b.id;
      }
      if (b.nodes.size() >= 2) {
        junction_arms[static_cast<size_t>(b.nodes.front())].push_back({b.id, b.nodes[1]});
        junction_arms[static_cast<size_t>(b.nodes.back())].push_back(
            {b.id, b.nodes[b.nodes.size() - 2]});
      }
    }
    vbranch.assign(static_cast<size_t>(nv), 0);
    std::vector<int> deg = s.degrees();
    for (int i = 0; i < nv; ++i) {
      const int n = v.from_graph[static_cast<size_t>(g.vnode[static_cast<size_t>(i)])];
      if (deg[static_cast<size_t>(n)] >= 3) {
        const Vec3 p = mesh_.V.row(i).transpose();
        const Vec3 c = s.nodes[static_cast<size_t>(n)].position;
        Vec3 dir = p - c;
        const double l = dir.norm();
        if (l > 0) dir /= l;
        int best = -1;
        double best_cos = -2;
        for (const auto& [bid, m] : junction_arms[static_cast<size_t>(n)]) {
          Vec3 e = s.nodes[static_cast<size_t>(m)].position - c;
          const double le = e.norm();
          const double cs = le > 0 ? dir.dot(e / le) : -1;
          if (cs > best_cos || (cs == best_cos && bid < best)) {
            best_cos = cs;
            best = bid;
          }
        }
        vbranch[static_cast<size_t>(i)] = best;
      } else {
        vbranch[static_cast<size_t>(i)] = node_branch[static_cast<size_t>(n)];
      }
    }
    int relabelled = 0;
    const int nb = static_cast<int>(s.branches.size());
    for (int round = 0; round < 50; ++round) {
      // Components of each branch's vertex set.
      std::vector<int> comp(static_cast<size_t>(nv), -1), comp_size, comp_branch, comp_min;
      for (int sidx = 0; sidx < nv; ++sidx) {
        if (comp[static_cast<size_t>(sidx)] >= 0) continue;
        const int c = static_cast<int>(comp_size.size());
        const int br = vbranch[static_cast<size_t>(sidx)];
        std::vector<int> stack{sidx};
        comp[static_cast<size_t>(sidx)] = c;
        int size = 0;
        while (!stack.empty()) {
          const int u = stack.back();
          stack.pop_back();
          ++size;
          for (int k = adj_.off[static_cast<size_t>(u)]; k < adj_.off[static_cast<size_t>(u) + 1];
               ++k) {
            const int w = adj_.nbr[static_cast<size_t>(k)];
            if (comp[static_cast<size_t>(w)] < 0 && vbranch[static_cast<size_t>(w)] == br) {
              comp[static_cast<size_t>(w)] = c;
              stack.push_back(w);
            }
          }
        }
        comp_size.push_back(size);
        comp_branch.push_back(br);
        comp_min.push_back(sidx);
      }
      // The main component of each branch: the largest (ties: lowest vertex).
      std::vector<int> main_comp(static_cast<size_t>(nb), -1);
      for (size_t c = 0; c < comp_size.size(); ++c) {
        int& m = main_comp[static_cast<size_t>(comp_branch[c])];
        if (m < 0 || comp_size[c] > comp_size[static_cast<size_t>(m)]) m = static_cast<int>(c);
      }
      // Each stray component joins the branch it shares most edges with.
      std::vector<std::vector<int>> members(comp_size.size());
      for (int i = 0; i < nv; ++i) {
        const int c = comp[static_cast<size_t>(i)];
        if (main_comp[static_cast<size_t>(comp_branch[static_cast<size_t>(c)])] != c)
          members[static_cast<size_t>(c)].push_back(i);
      }
      int changed = 0;
      std::vector<int> new_branch = vbranch;
      for (size_t c = 0; c < comp_size.size(); ++c) {
        if (members[c].empty()) continue;
        std::vector<int> votes(static_cast<size_t>(nb), 0);
        for (int u : members[c])
          for (int k = adj_.off[static_cast<size_t>(u)]; k < adj_.off[static_cast<size_t>(u) + 1];
               ++k) {
            const int w = adj_.nbr[static_cast<size_t>(k)];
            if (comp[static_cast<size_t>(w)] != static_cast<int>(c))
              ++votes[static_cast<size_t>(vbranch[static_cast<size_t>(w)])];
          }
        int target = -1;
        for (int b = 0; b < nb; ++b)
          if (votes[static_cast<size_t>(b)] > 0 &&
              (target < 0 || votes[static_cast<size_t>(b)] > votes[static_cast<size_t>(target)]))
            target = b;
        if (target < 0) continue;
        for (int u : members[c]) new_branch[static_cast<size_t>(u)] = target;
        changed += static_cast<int>(members[c].size());
      }
      if (changed == 0) break;
      // Relabelled vertices take the nearest node of their new branch.
      for (int i = 0; i < nv; ++i) {
        if (new_branch[static_cast<size_t>(i)] == vbranch[static_cast<size_t>(i)]) continue;
        const SkeletonBranch& b =
            s.branches[static_cast<size_t>(new_branch[static_cast<size_t>(i)])];
        const Vec3 p = mesh_.V.row(i).transpose();
        int best = b.nodes.front();
        double bd = std::numeric_limits<double>::infinity();
        for (int n : b.nodes) {
          const double d = (s.nodes[static_cast<size_t>(n)].position - p).squaredNorm();
          if (d < bd) {
            bd = d;
            best = n;
          }
        }
        g.vnode[static_cast<size_t>(i)] = v.to_graph[static_cast<size_t>(best)];
      }
      vbranch = new_branch;
      relabelled += changed;
    }
    return relabelled;
  }

  // True if surface vertex i sees the point q: the segment from q to a point just beneath the
  // vertex (two margins inward along its normal, so that the ray neither grazes the vertex's own
  // faces nor depends on how a tessellated convex patch bends) crosses no face.
  bool sees(int i, const Vec3& q) const {
    const Vec3 p = mesh_.V.row(i).transpose() - 2 * margin_ * normal_.row(i).transpose();
    Vec3 d = p - q;
    const double len = d.norm();
    if (!(len > 0)) return true;
    d /= len;
    return !(bvh_.first_hit(q, d, 0.0) < len);
  }

  // Continuous coordinate of every vertex on its branch: its position projected on the branch
  // polyline (see FinalizeOptions::projection), then smoothed over the branch region. Returns the
  // number of vertices whose coordinate lies outside the window around their node.
  int coordinates(Skeleton& s) const {
    const int nv = mesh_.num_vertices();
    const bool visible = opt_.projection == "visible";
    // Index of each node in each branch it belongs to.
    std::vector<std::vector<std::pair<int, int>>> where(s.nodes.size());
    for (const SkeletonBranch& b : s.branches)
      for (size_t k = 0; k < b.nodes.size(); ++k)
        where[static_cast<size_t>(b.nodes[k])].push_back({b.id, static_cast<int>(k)});
    std::vector<double> t0(static_cast<size_t>(nv), 0.0);
    int reprojected = 0;
    struct Foot {
      double d2, t;
      Vec3 q;
    };
    std::vector<Foot> foot, candidates;
    for (int i = 0; i < nv; ++i) {
      const int bid = s.vertex_branch[static_cast<size_t>(i)];
      const SkeletonBranch& b = s.branches[static_cast<size_t>(bid)];
      const int n = s.vertex_node[static_cast<size_t>(i)];
      int k = 0;
      for (const auto& [wb, wk] : where[static_cast<size_t>(n)])
        if (wb == bid) {
          k = wk;
          break;
        }
      if (b.nodes.size() < 2) {
        t0[static_cast<size_t>(i)] = 0;
        continue;
      }
      const int last = static_cast<int>(b.nodes.size()) - 1;
      const Vec3 p = mesh_.V.row(i).transpose();
      // The foot of p on every segment of the branch.
      foot.resize(static_cast<size_t>(last));
      for (int j = 0; j < last; ++j) {
        const Vec3 a = s.nodes[static_cast<size_t>(b.nodes[static_cast<size_t>(j)])].position;
        const Vec3 c = s.nodes[static_cast<size_t>(b.nodes[static_cast<size_t>(j) + 1])].position;
        const Vec3 ac = c - a;
        const double l2 = ac.squaredNorm();
        const double u = l2 > 0 ? std::clamp((p - a).dot(ac) / l2, 0.0, 1.0) : 0.0;
        const Vec3 q = a + u * ac;
        foot[static_cast<size_t>(j)] = {
            (q - p).squaredNorm(),
            b.arc[static_cast<size_t>(j)] +
                u * (b.arc[static_cast<size_t>(j) + 1] - b.arc[static_cast<size_t>(j)]),
            q};
      }
      // The method's record: the nearest foot within the window around the vertex's node.
      const int lo = std::max(0, k - opt_.projection_window);
      const int hi = std::min(last, k + opt_.projection_window);
      double best_d = std::numeric_limits<double>::infinity(),
             best_t = b.arc[static_cast<size_t>(k)];
      for (int j = lo; j < hi; ++j)
        if (foot[static_cast<size_t>(j)].d2 < best_d) {
          best_d = foot[static_cast<size_t>(j)].d2;
          best_t = foot[static_cast<size_t>(j)].t;
        }
      if (visible) {
        // The geometry: the nearest visible foot among the local minima of the distance along
        // the whole branch (a few, nearest first).
        candidates.clear();
        for (int j = 0; j < last; ++j) {
          const double d = foot[static_cast<size_t>(j)].d2;
          if ((j == 0 || d <= foot[static_cast<size_t>(j) - 1].d2) &&
              (j + 1 == last || d <= foot[static_cast<size_t>(j) + 1].d2))
            candidates.push_back(foot[static_cast<size_t>(j)]);
        }
        std::sort(candidates.begin(), candidates.end(), [](const Foot& x, const Foot& y) {
          return x.d2 < y.d2 || (x.d2 == y.d2 && x.t < y.t);
        });
        const size_t tries = std::min<size_t>(candidates.size(), 6);
        for (size_t c = 0; c < tries; ++c) {
          // Within the window already: the record agrees with the geometry.
          if (candidates[c].d2 >= best_d) break;
          if (!sees(i, candidates[c].q)) continue;
          best_t = candidates[c].t;
          ++reprojected;
          break;
        }
      }
      t0[static_cast<size_t>(i)] = best_t;
    }
    std::vector<double> t = t0, next(static_cast<size_t>(nv));
    for (int it = 0; it < opt_.coordinate_smoothing; ++it) {
      for (int i = 0; i < nv; ++i) {
        const int bid = s.vertex_branch[static_cast<size_t>(i)];
        double sum = t0[static_cast<size_t>(i)];
        int cnt = 1;
        for (int k = adj_.off[static_cast<size_t>(i)]; k < adj_.off[static_cast<size_t>(i) + 1];
             ++k) {
          const int w = adj_.nbr[static_cast<size_t>(k)];
          if (s.vertex_branch[static_cast<size_t>(w)] != bid) continue;
          sum += t[static_cast<size_t>(w)];
          ++cnt;
        }
        next[static_cast<size_t>(i)] = sum / cnt;
      }
      t.swap(next);
    }
    s.vertex_coord.resize(static_cast<size_t>(nv));
    for (int i = 0; i < nv; ++i) {
      SkeletonCoordinate c;
      c.branch = s.vertex_branch[static_cast<size_t>(i)];
      const SkeletonBranch& b = s.branches[static_cast<size_t>(c.branch)];
      c.t = std::clamp(t[static_cast<size_t>(i)], 0.0, b.length);
      c.point = s.point_at(c.branch, c.t);
      s.vertex_coord[static_cast<size_t>(i)] = c;
    }
    return reprojected;
  }

 private:
  const Mesh& mesh_;
  FinalizeOptions opt_;
  TriangleBvh bvh_;
  Adjacency adj_;
  Eigen::VectorXd area_;
  Eigen::MatrixXd normal_;  // per vertex, unit (zero where undefined)
  double margin_ = 0;
};

int mesh_genus(const Mesh& mesh) {
  // Closed manifold: E = 3F/2, chi = V - E + F = 2 - 2g.
  const long chi =
      static_cast<long>(mesh.num_vertices()) - 3L * mesh.num_faces() / 2 + mesh.num_faces();
  return static_cast<int>(std::max(0L, (2 - chi) / 2));
}

}  // namespace

namespace {

// Excursions along a branch: a run of nodes entered and left by long steps whose two bracketing
// nodes are close to each other (the contracted curve went out along a collapsed sheet and came
// back: long straight edges through or outside the body in the skeleton's picture). The run's
// positions are replaced by the straight interpolation between its bracketing nodes, by index.
// A step is long if it exceeds `jump_ratio` times the branch's median step; the run is an
// excursion if the bracket is shorter than half the shorter of its two long steps, and both
// bracketing nodes are interior nodes of the branch. Returns the nodes moved.
int remove_excursions(Graph& g, const View& view, double jump_ratio) {
  int moved = 0;
  for (const SkeletonBranch& b : view.s.branches) {
    const size_t n = b.nodes.size();
    if (n < 4) continue;
    std::vector<int> gi(n);
    for (size_t i = 0; i < n; ++i) gi[i] = view.to_graph[static_cast<size_t>(b.nodes[i])];
    std::vector<double> step(n - 1);
    for (size_t i = 0; i + 1 < n; ++i)
      step[i] = (g.pos[static_cast<size_t>(gi[i + 1])] - g.pos[static_cast<size_t>(gi[i])]).norm();
    std::vector<double> sorted = step;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                     sorted.end());
    const double median = sorted[sorted.size() / 2];
    if (!(median > 0)) continue;
    // Both bracketing nodes are interior: next to a feature node a V-shaped start is how a
    // branch leaves a misplaced junction, not an excursion (seen at a TOSCA wolf's ear).
    for (size_t in = 1; in + 1 < n; ++in) {
      if (step[in] <= jump_ratio * median) continue;
      // Find the first long step after `in` whose far node comes back close to node `in`.
      for (size_t out = in + 1; out + 2 < n; ++out) {
        if (step[out] <= jump_ratio * median) continue;
        const Vec3& a = g.pos[static_cast<size_t>(gi[in])];
        const Vec3& c = g.pos[static_cast<size_t>(gi[out + 1])];
        if ((c - a).norm() < 0.5 * std::min(step[in], step[out])) {
          for (size_t k = in + 1; k <= out; ++k) {
            const double t = static_cast<double>(k - in) / static_cast<double>(out + 1 - in);
            g.pos[static_cast<size_t>(gi[k])] = (1 - t) * a + t * c;
            ++moved;
          }
          for (size_t k = in; k <= out; ++k)
            step[k] =
                (g.pos[static_cast<size_t>(gi[k + 1])] - g.pos[static_cast<size_t>(gi[k])]).norm();
          in = out;
        }
        break;
      }
    }
  }
  return moved;
}

}  // namespace

Skeleton finalize_skeleton(const Mesh& mesh, const RawSkeleton& raw, const FinalizeOptions& opt,
                           FinalizeStats* stats) {
  const int nv = mesh.num_vertices();
  const int nn = static_cast<int>(raw.node_positions.size());
  if (nn == 0) throw AlgorithmError("finalize_skeleton: the raw skeleton has no nodes");
  if (static_cast<int>(raw.vertex_node.size()) != nv)
    throw AlgorithmError("finalize_skeleton: vertex_node has " +
                         std::to_string(raw.vertex_node.size()) + " entries for " +
                         std::to_string(nv) + " vertices");
  for (int n : raw.vertex_node)
    if (n < 0 || n >= nn) throw AlgorithmError("finalize_skeleton: vertex_node out of range");
  for (const auto& e : raw.edges)
    if (e[0] < 0 || e[1] < 0 || e[0] >= nn || e[1] >= nn)
      throw AlgorithmError("finalize_skeleton: edge node out of range");
  for (const auto& p : raw.node_positions)
    if (!p.allFinite()) throw AlgorithmError("finalize_skeleton: non-finite node position");
  if (opt.projection != "visible" && opt.projection != "window")
    throw InvalidInputError("finalize options",
                            "projection must be visible or window, not '" + opt.projection + "'");
  FinalizeStats st;
  st.raw_nodes = nn;

  Graph g;
  g.pos = raw.node_positions;
  g.adj.assign(static_cast<size_t>(nn), {});
  g.alive.assign(static_cast<size_t>(nn), 1);
  g.vnode = raw.vertex_node;
  for (const auto& e : raw.edges) g.add_edge(e[0], e[1]);
  // Nodes without vertices and without edges carry nothing: drop them before connecting.
  {
    std::vector<int> cnt = g.counts();
    for (int n = 0; n < nn; ++n)
      if (cnt[static_cast<size_t>(n)] == 0 && g.adj[static_cast<size_t>(n)].empty() &&
          g.num_alive() > 1)
        g.kill(n);
  }
  connect_components(g);
  st.removed_cycle_edges = limit_cycles(g, mesh_genus(mesh));

  Finalizer fin(mesh, opt);
  std::vector<int> vbranch;
  View view;
  for (int round = 0; round < 20; ++round) {
    st.removed_empty_nodes += remove_empty_nodes(g);
    int failed = 0;
    st.nodes_moved_inside += fin.centre(g, &failed);
    while (fin.prune_one(g)) {
      ++st.pruned_branches;
      st.removed_empty_nodes += remove_empty_nodes(g);
    }
    st.nodes_moved_inside += fin.centre(g, &failed);
    st.nodes_outside = failed;
    view = make_view(g);
    st.relabelled_vertices += fin.assign_branches(g, view, vbranch);
    std::vector<int> cnt = g.counts();
    bool empty = false;
    for (size_t n = 0; n < g.pos.size(); ++n) empty = empty || (g.alive[n] && cnt[n] == 0);
    if (!empty) break;
  }
  view = make_view(g);
  if (opt.excursion_jump_ratio > 0) {
    st.excursion_nodes = remove_excursions(g, view, opt.excursion_jump_ratio);
    if (st.excursion_nodes > 0) view = make_view(g);
  }
  for (const auto& n : view.s.nodes)
    if (n.vertices.empty())
      log_warning("finalize_skeleton: node " + std::to_string(n.id) + " owns no surface vertex");
  Skeleton s = std::move(view.s);
  s.mesh_vertices = nv;
  s.mesh_faces = mesh.num_faces();
  s.vertex_node.resize(static_cast<size_t>(nv));
  for (int i = 0; i < nv; ++i)
    s.vertex_node[static_cast<size_t>(i)] =
        view.from_graph[static_cast<size_t>(g.vnode[static_cast<size_t>(i)])];
  s.vertex_branch = vbranch;
  st.reprojected_vertices = fin.coordinates(s);
  for (auto& n : s.nodes) {
    double sum = 0;
    for (int v : n.vertices) sum += (mesh.V.row(v).transpose() - n.position).norm();
    n.radius = n.vertices.empty() ? 0.0 : sum / static_cast<double>(n.vertices.size());
  }
  if (st.nodes_outside > 0)
    log_warning("finalize_skeleton: " + std::to_string(st.nodes_outside) +
                " nodes could not be moved inside the surface");
  {
    std::ostringstream os;
    os << "finalize: " << st.raw_nodes << " raw nodes -> " << s.nodes.size() << " nodes, "
       << s.terminals.size() << " terminals, " << s.junctions.size() << " junctions; removed "
       << st.removed_empty_nodes << " empty nodes, pruned " << st.pruned_branches
       << " branches, relabelled " << st.relabelled_vertices << " vertices, cut "
       << st.removed_cycle_edges << " cycle edges, moved " << st.nodes_moved_inside
       << " nodes inside, straightened " << st.excursion_nodes << " excursion nodes, reprojected "
       << st.reprojected_vertices << " vertex coordinates";
    log_verbose(os.str());
  }
  if (stats) *stats = st;
  return s;
}

}  // namespace xparam
