#include "common/skeleton.h"

#include <algorithm>
#include <limits>
#include <map>
#include <queue>
#include <utility>

#include "common/errors.h"

namespace xparam {
namespace {

std::vector<std::vector<int>> adjacency(const Skeleton& s) {
  std::vector<std::vector<int>> adj(s.nodes.size());
  for (const auto& e : s.edges) {
    adj[static_cast<size_t>(e[0])].push_back(e[1]);
    adj[static_cast<size_t>(e[1])].push_back(e[0]);
  }
  for (auto& a : adj) std::sort(a.begin(), a.end());
  return adj;
}

double edge_length(const Skeleton& s, int a, int b) {
  return (s.nodes[static_cast<size_t>(a)].position - s.nodes[static_cast<size_t>(b)].position).norm();
}

// Dijkstra distances from `src` over the skeleton graph.
std::vector<double> graph_distances(const Skeleton& s, const std::vector<std::vector<int>>& adj,
                                    int src) {
  std::vector<double> d(s.nodes.size(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  d[static_cast<size_t>(src)] = 0;
  q.push({0, src});
  while (!q.empty()) {
    auto [du, u] = q.top();
    q.pop();
    if (du > d[static_cast<size_t>(u)]) continue;
    for (int v : adj[static_cast<size_t>(u)]) {
      double nd = du + edge_length(s, u, v);
      if (nd < d[static_cast<size_t>(v)]) {
        d[static_cast<size_t>(v)] = nd;
        q.push({nd, v});
      }
    }
  }
  return d;
}

Eigen::Vector3d vec3(const json& j, const std::string& path, const std::string& what) {
  if (!j.is_array() || j.size() != 3)
    throw InvalidInputError(path, what + " must be an array of 3 numbers");
  Eigen::Vector3d p;
  for (int k = 0; k < 3; ++k) {
    if (!j[static_cast<size_t>(k)].is_number())
      throw InvalidInputError(path, what + " must be an array of 3 numbers");
    p[k] = j[static_cast<size_t>(k)].get<double>();
  }
  if (!p.allFinite()) throw InvalidInputError(path, what + " is not finite");
  return p;
}

json vec_json(const Eigen::Vector3d& p) { return json::array({p.x(), p.y(), p.z()}); }

}  // namespace

std::vector<int> Skeleton::degrees() const {
  std::vector<int> deg(nodes.size(), 0);
  for (const auto& e : edges) {
    ++deg[static_cast<size_t>(e[0])];
    ++deg[static_cast<size_t>(e[1])];
  }
  return deg;
}

Eigen::Vector3d Skeleton::point_at(int branch, double t) const {
  const SkeletonBranch& b = branches.at(static_cast<size_t>(branch));
  if (b.nodes.size() == 1) return nodes[static_cast<size_t>(b.nodes[0])].position;
  t = std::clamp(t, 0.0, b.length);
  auto it = std::upper_bound(b.arc.begin(), b.arc.end(), t);
  size_t i = static_cast<size_t>(std::max<long>(1, std::min<long>(it - b.arc.begin(),
                                                                  static_cast<long>(b.arc.size()) - 1)));
  double seg = b.arc[i] - b.arc[i - 1];
  double u = seg > 0 ? (t - b.arc[i - 1]) / seg : 0.0;
  return (1 - u) * nodes[static_cast<size_t>(b.nodes[i - 1])].position +
         u * nodes[static_cast<size_t>(b.nodes[i])].position;
}

void rebuild_skeleton_topology(Skeleton& s) {
  for (auto& e : s.edges)
    if (e[0] > e[1]) std::swap(e[0], e[1]);
  std::sort(s.edges.begin(), s.edges.end());
  s.edges.erase(std::unique(s.edges.begin(), s.edges.end()), s.edges.end());
  auto adj = adjacency(s);
  std::vector<int> deg = s.degrees();
  s.terminals.clear();
  s.junctions.clear();
  for (size_t i = 0; i < s.nodes.size(); ++i) {
    if (deg[i] == 1) s.terminals.push_back(static_cast<int>(i));
    if (deg[i] >= 3) s.junctions.push_back(static_cast<int>(i));
  }
  auto is_feature = [&](int v) { return deg[static_cast<size_t>(v)] != 2; };
  // Walk chains from every feature node along each incident edge.
  s.branches.clear();
  std::map<std::pair<int, int>, char> used;  // directed edge used
  auto walk = [&](int start, int next) {
    SkeletonBranch b;
    b.nodes.push_back(start);
    int prev = start, cur = next;
    used[{start, next}] = 1;
    while (true) {
      b.nodes.push_back(cur);
      if (is_feature(cur) || cur == start) break;
      const auto& nb = adj[static_cast<size_t>(cur)];
      int nxt = nb[0] == prev ? nb[1] : nb[0];
      used[{cur, nxt}] = 1;
      prev = cur;
      cur = nxt;
    }
    used[{b.nodes.back(), b.nodes[b.nodes.size() - 2]}] = 1;
    return b;
  };
  std::vector<SkeletonBranch> found;
  for (size_t v = 0; v < s.nodes.size(); ++v) {
    if (!is_feature(static_cast<int>(v))) continue;
    for (int w : adj[v]) {
      if (used.count({static_cast<int>(v), w})) continue;
      found.push_back(walk(static_cast<int>(v), w));
    }
  }
  // Pure cycles without features: start at their smallest node.
  std::vector<char> covered(s.nodes.size(), 0);
  for (const auto& b : found)
    for (int n : b.nodes) covered[static_cast<size_t>(n)] = 1;
  for (size_t v = 0; v < s.nodes.size(); ++v) {
    if (covered[v] || adj[v].size() != 2) continue;
    SkeletonBranch b = walk(static_cast<int>(v), adj[v][0]);
    for (int n : b.nodes) covered[static_cast<size_t>(n)] = 1;
    found.push_back(b);
  }
  // Isolated single node (degenerate skeleton): one branch of length 0.
  if (found.empty() && s.nodes.size() == 1) {
    SkeletonBranch b;
    b.nodes = {0};
    found.push_back(b);
  }
  for (auto& b : found) {
    // Canonical direction: smaller end first (ties: smaller second node).
    if (b.nodes.front() > b.nodes.back() ||
        (b.nodes.front() == b.nodes.back() && b.nodes.size() > 2 && b.nodes[1] > b.nodes[b.nodes.size() - 2]))
      std::reverse(b.nodes.begin(), b.nodes.end());
  }
  std::sort(found.begin(), found.end(), [](const SkeletonBranch& a, const SkeletonBranch& b) {
    return a.nodes < b.nodes;
  });
  for (size_t i = 0; i < found.size(); ++i) {
    SkeletonBranch& b = found[i];
    b.id = static_cast<int>(i);
    b.arc.assign(b.nodes.size(), 0.0);
    for (size_t k = 1; k < b.nodes.size(); ++k)
      b.arc[k] = b.arc[k - 1] + edge_length(s, b.nodes[k - 1], b.nodes[k]);
    b.length = b.arc.back();
  }
  s.branches = std::move(found);
  // D: the longest shortest path; for a tree, two sweeps from any node find it exactly, but we
  // take the max over all feature nodes for graphs with cycles.
  s.D = 0;
  std::vector<int> sources = s.terminals;
  if (sources.empty() && !s.nodes.empty()) sources.push_back(0);
  for (int src : sources) {
    auto d = graph_distances(s, adj, src);
    for (double x : d)
      if (std::isfinite(x)) s.D = std::max(s.D, x);
  }
}

json skeleton_to_json(const Skeleton& s) {
  json nodes = json::array();
  for (const auto& n : s.nodes)
    nodes.push_back({{"id", n.id}, {"position", vec_json(n.position)}, {"radius", n.radius},
                     {"vertices", n.vertices}});
  json edges = json::array();
  for (const auto& e : s.edges) edges.push_back({e[0], e[1]});
  json branches = json::array();
  for (const auto& b : s.branches)
    branches.push_back({{"id", b.id}, {"nodes", b.nodes}, {"arc", b.arc}, {"length", b.length}});
  json vb = json::array(), vt = json::array(), vp = json::array();
  for (const auto& c : s.vertex_coord) {
    vb.push_back(c.branch);
    vt.push_back(c.t);
    vp.push_back(vec_json(c.point));
  }
  return {{"schema", schema_tag("skeleton", kSkeletonSchemaMajor)},
          {"mesh", {{"vertices", s.mesh_vertices}, {"faces", s.mesh_faces}}},
          {"D", s.D},
          {"terminals", s.terminals},
          {"junctions", s.junctions},
          {"nodes", std::move(nodes)},
          {"edges", std::move(edges)},
          {"branches", std::move(branches)},
          {"vertex_node", s.vertex_node},
          {"vertex_branch", std::move(vb)},
          {"vertex_t", std::move(vt)},
          {"vertex_point", std::move(vp)}};
}

Skeleton skeleton_from_json(const json& doc, const std::string& path) {
  Skeleton s;
  const json& mesh = require_field(doc, path, "mesh");
  s.mesh_vertices = json_int_value(mesh, "vertices", 0);
  s.mesh_faces = json_int_value(mesh, "faces", 0);
  const json& nodes = require_array(doc, path, "nodes");
  if (nodes.empty()) throw InvalidInputError(path, "skeleton has no nodes");
  const int nn = static_cast<int>(nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    const json& n = nodes[i];
    SkeletonNode node;
    node.id = json_int_value(n, "id", -1);
    if (node.id != static_cast<int>(i))
      throw InvalidInputError(path, "nodes[" + std::to_string(i) + "] has id " +
                                        std::to_string(node.id) + " (ids must be 0..n-1 in order)");
    node.position = vec3(require_field(n, path, "position"), path,
                         "nodes[" + std::to_string(i) + "].position");
    node.radius = n.value("radius", 0.0);
    if (n.contains("vertices")) node.vertices = json_ints(n["vertices"]);
    s.nodes.push_back(std::move(node));
  }
  for (const auto& e : require_array(doc, path, "edges")) {
    if (!e.is_array() || e.size() != 2) throw InvalidInputError(path, "edges must be [a, b] pairs");
    int a = json_int(e[0]), b = json_int(e[1]);
    if (a < 0 || b < 0 || a >= nn || b >= nn || a == b)
      throw InvalidInputError(path, "edge [" + std::to_string(a) + ", " + std::to_string(b) +
                                        "] has a node id out of range 0.." + std::to_string(nn - 1));
    s.edges.push_back({a, b});
  }
  rebuild_skeleton_topology(s);
  s.D = require_field(doc, path, "D").get<double>();
  if (!(s.D > 0) && nn > 1) throw InvalidInputError(path, "D must be positive");
  s.vertex_node = json_ints(require_array(doc, path, "vertex_node"));
  const size_t nv = s.vertex_node.size();
  if (s.mesh_vertices != static_cast<int>(nv))
    throw InvalidInputError(path, "vertex_node has " + std::to_string(nv) +
                                      " entries but mesh.vertices is " +
                                      std::to_string(s.mesh_vertices));
  for (int v : s.vertex_node)
    if (v < 0 || v >= nn) throw InvalidInputError(path, "vertex_node has a node id out of range");
  const json& vb = require_array(doc, path, "vertex_branch");
  const json& vt = require_array(doc, path, "vertex_t");
  const json& vp = require_array(doc, path, "vertex_point");
  if (vb.size() != nv || vt.size() != nv || vp.size() != nv)
    throw InvalidInputError(path, "vertex_branch, vertex_t and vertex_point must have one entry "
                                  "per vertex (" + std::to_string(nv) + ")");
  s.vertex_branch.resize(nv);
  s.vertex_coord.resize(nv);
  const int nb = static_cast<int>(s.branches.size());
  for (size_t i = 0; i < nv; ++i) {
    SkeletonCoordinate c;
    c.branch = json_int(vb[i]);
    if (c.branch < 0 || c.branch >= nb)
      throw InvalidInputError(path, "vertex_branch[" + std::to_string(i) + "] out of range");
    c.t = vt[i].get<double>();
    c.point = vec3(vp[i], path, "vertex_point[" + std::to_string(i) + "]");
    s.vertex_branch[i] = c.branch;
    s.vertex_coord[i] = c;
  }
  return s;
}

}  // namespace xparam
