#include "smooth.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <future>
#include <limits>
#include <optional>
#include <queue>

#include "common/aabb_tree.h"
#include "common/errors.h"
#include "common/log.h"
#include "common/mean_value_weights.h"

namespace xparam {
namespace {

using Adjacency = std::vector<std::vector<int>>;

Adjacency vertex_adjacency(const Mesh& m) {
  Adjacency adj(static_cast<size_t>(m.num_vertices()));
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      adj[static_cast<size_t>(a)].push_back(b);
      adj[static_cast<size_t>(b)].push_back(a);
    }
  for (auto& a : adj) {
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
  }
  return adj;
}

// Edge-length Dijkstra distance from a set of seed vertices, restricted to `allowed` vertices.
std::vector<double> distance_from(const Mesh& m, const Adjacency& adj, const std::vector<int>& seeds,
                                  const std::vector<char>& allowed) {
  std::vector<double> d(adj.size(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  for (int s : seeds) {
    d[static_cast<size_t>(s)] = 0;
    q.push({0.0, s});
  }
  while (!q.empty()) {
    auto [du, u] = q.top();
    q.pop();
    if (du > d[static_cast<size_t>(u)]) continue;
    for (int v : adj[static_cast<size_t>(u)]) {
      if (!allowed[static_cast<size_t>(v)]) continue;
      double nd = du + (m.V.row(u) - m.V.row(v)).norm();
      if (nd < d[static_cast<size_t>(v)]) {
        d[static_cast<size_t>(v)] = nd;
        q.push({nd, v});
      }
    }
  }
  return d;
}

}  // namespace

json smooth_options_to_json(const SmoothOptions& o) {
  return {{"hint-weight", o.hint_weight}, {"grow-rings", o.grow_rings}};
}

SmoothResult smooth_part_boundaries(const Mesh& S, const Mesh& T, const Segmentation& seg,
                                    const std::vector<PartImages>& images,
                                    const Eigen::SparseMatrix<double>& W,
                                    const SmoothOptions& options, const AabbTree* target_tree) {
  const int nv = S.num_vertices();
  const int np = static_cast<int>(seg.parts.size());
  if (static_cast<int>(images.size()) != np)
    throw AlgorithmError("smooth_part_boundaries: " + std::to_string(images.size()) +
                         " part images for " + std::to_string(np) + " parts");
  if (W.rows() != nv || W.cols() != nv)
    throw AlgorithmError("smooth_part_boundaries: weight matrix size does not match the mesh");
  const Adjacency adj = vertex_adjacency(S);

  // Membership of vertices in parts (through the parts' faces) and the images they receive.
  std::vector<std::vector<int>> member(static_cast<size_t>(nv));
  for (int k = 0; k < np; ++k) {
    std::vector<int> vs;
    for (int f : seg.parts[static_cast<size_t>(k)].source.faces)
      for (int c = 0; c < 3; ++c) vs.push_back(S.F(f, c));
    std::sort(vs.begin(), vs.end());
    vs.erase(std::unique(vs.begin(), vs.end()), vs.end());
    for (int v : vs) member[static_cast<size_t>(v)].push_back(k);
  }
  struct Image {
    int part;
    Eigen::Vector3d p;
  };
  std::vector<std::vector<Image>> img(static_cast<size_t>(nv));
  for (int k = 0; k < np; ++k) {
    const PartImages& pi = images[static_cast<size_t>(k)];
    for (size_t i = 0; i < pi.vertices.size(); ++i) {
      int v = pi.vertices[i], f = pi.target_face[i];
      if (v < 0 || v >= nv || f < 0) continue;
      if (f >= T.num_faces())
        throw AlgorithmError("smooth_part_boundaries: part " + std::to_string(k) +
                             " maps vertex " + std::to_string(v) + " to target face " +
                             std::to_string(f) + ", out of range");
      const Eigen::Vector3d& b = pi.bary[i];
      Eigen::Vector3d p = b[0] * T.V.row(T.F(f, 0)).transpose() +
                          b[1] * T.V.row(T.F(f, 1)).transpose() +
                          b[2] * T.V.row(T.F(f, 2)).transpose();
      img[static_cast<size_t>(v)].push_back({k, p});
    }
  }

  SmoothResult res;
  res.position = Eigen::MatrixXd::Zero(nv, 3);
  res.status.assign(static_cast<size_t>(nv), SmoothStatus::kPartImage);
  // Free vertices: overlaps (member of >= 2 parts) and vertices without image.
  std::vector<char> free_v(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v) {
    const auto& im = img[static_cast<size_t>(v)];
    if (im.empty()) {
      free_v[static_cast<size_t>(v)] = 1;
      res.status[static_cast<size_t>(v)] = SmoothStatus::kFilled;
    } else if (member[static_cast<size_t>(v)].size() >= 2 || im.size() >= 2) {
      free_v[static_cast<size_t>(v)] = 1;
      res.status[static_cast<size_t>(v)] = SmoothStatus::kBlended;
    } else {
      res.position.row(v) = im[0].p.transpose();
    }
  }
  for (int r = 0; r < options.grow_rings; ++r) {
    std::vector<int> add;
    for (int v = 0; v < nv; ++v)
      if (free_v[static_cast<size_t>(v)])
        for (int w : adj[static_cast<size_t>(v)])
          if (!free_v[static_cast<size_t>(w)]) add.push_back(w);
    for (int w : add) {
      free_v[static_cast<size_t>(w)] = 1;
      res.status[static_cast<size_t>(w)] = SmoothStatus::kBlended;
    }
  }

  // Hints: blend a vertex's images by its depth inside each part (distance to that part's
  // boundary), i.e. by its position across the overlap band (eq. 3.12), then put the blend
  // on the target surface (closest point), so the hint lies on T.
  std::vector<std::vector<double>> depth(static_cast<size_t>(np));
  {
    for (int k = 0; k < np; ++k) {
      std::vector<char> in_part(static_cast<size_t>(nv), 0);
      for (int f : seg.parts[static_cast<size_t>(k)].source.faces)
        for (int c = 0; c < 3; ++c) in_part[static_cast<size_t>(S.F(f, c))] = 1;
      std::vector<int> seeds;
      for (const auto& b : seg.parts[static_cast<size_t>(k)].source.boundaries)
        for (int v : b.vertices) seeds.push_back(v);
      depth[static_cast<size_t>(k)] = distance_from(S, adj, seeds, in_part);
    }
  }
  std::optional<AabbTree> own_tree;
  if (!target_tree) target_tree = &own_tree.emplace(T);
  const AabbTree& tree = *target_tree;
  std::vector<int> hinted;
  std::vector<Eigen::Vector3d> hint(static_cast<size_t>(nv), Eigen::Vector3d::Zero());
  std::vector<char> has_hint(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v) {
    if (!free_v[static_cast<size_t>(v)]) continue;
    const auto& im = img[static_cast<size_t>(v)];
    if (im.empty()) continue;
    Eigen::Vector3d h = Eigen::Vector3d::Zero();
    double wsum = 0;
    for (const auto& x : im) {
      double d = depth[static_cast<size_t>(x.part)][static_cast<size_t>(v)];
      double w = std::isfinite(d) ? d : 0.0;
      h += w * x.p;
      wsum += w;
    }
    if (wsum <= 0) {
      h.setZero();
      for (const auto& x : im) h += x.p;
      h /= static_cast<double>(im.size());
    } else {
      h /= wsum;
    }
    if (im.size() > 1) h = tree.closest_point(h).point;
    hint[static_cast<size_t>(v)] = h;
    has_hint[static_cast<size_t>(v)] = 1;
    hinted.push_back(v);
  }

  // Unknown numbering.
  std::vector<int> col(static_cast<size_t>(nv), -1);
  std::vector<int> unknowns;
  for (int v = 0; v < nv; ++v)
    if (free_v[static_cast<size_t>(v)]) {
      col[static_cast<size_t>(v)] = static_cast<int>(unknowns.size());
      unknowns.push_back(v);
    }
  if (unknowns.empty()) return res;

  // Every connected free region needs a constrained neighbour or a hint.
  {
    std::vector<int> comp(static_cast<size_t>(nv), -1);
    for (int s : unknowns) {
      if (comp[static_cast<size_t>(s)] >= 0) continue;
      bool anchored = false;
      std::queue<int> q;
      q.push(s);
      comp[static_cast<size_t>(s)] = res.regions;
      while (!q.empty()) {
        int u = q.front();
        q.pop();
        if (has_hint[static_cast<size_t>(u)]) anchored = true;
        for (int w : adj[static_cast<size_t>(u)]) {
          if (!free_v[static_cast<size_t>(w)]) {
            anchored = true;
          } else if (comp[static_cast<size_t>(w)] < 0) {
            comp[static_cast<size_t>(w)] = res.regions;
            q.push(w);
          }
        }
      }
      if (!anchored) {
        int part = member[static_cast<size_t>(s)].empty() ? -1 : member[static_cast<size_t>(s)][0];
        throw AlgorithmError("smooth_part_boundaries: part " + std::to_string(part) +
                             ": a region of vertices around source vertex " + std::to_string(s) +
                             " has no image and no neighbour with an image");
      }
      ++res.regions;
    }
  }

  // Least squares: rows x_i - sum_j W_ij x_j = 0 (fixed x_j to the right-hand side) for every
  // free vertex, and w_h (x_i - hint_i) = 0 for the hinted ones (eqs. 3.16-3.25).
  const int n = static_cast<int>(unknowns.size());
  std::vector<Eigen::Triplet<double>> trips;
  std::vector<Eigen::Vector3d> rhs;
  int row = 0;
  for (int v : unknowns) {
    trips.emplace_back(row, col[static_cast<size_t>(v)], 1.0);
    rhs.push_back(Eigen::Vector3d::Zero());
    ++row;
  }
  // Off-diagonal terms of each row (W is column-major: read its rows through a row-major copy).
  Eigen::SparseMatrix<double, Eigen::RowMajor> Wr = W;
  for (int r = 0; r < n; ++r) {
    int v = unknowns[static_cast<size_t>(r)];
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(Wr, v); it; ++it) {
      int j = static_cast<int>(it.col());
      if (j == v) continue;
      if (col[static_cast<size_t>(j)] >= 0)
        trips.emplace_back(r, col[static_cast<size_t>(j)], -it.value());
      else
        rhs[static_cast<size_t>(r)] += it.value() * res.position.row(j).transpose();
    }
  }
  const double wh = options.hint_weight;
  for (int v : hinted) {
    trips.emplace_back(row, col[static_cast<size_t>(v)], wh);
    rhs.push_back(wh * hint[static_cast<size_t>(v)]);
    ++row;
  }
  Eigen::SparseMatrix<double> A(row, n);
  A.setFromTriplets(trips.begin(), trips.end());
  Eigen::MatrixXd B(row, 3);
  for (int r = 0; r < row; ++r) B.row(r) = rhs[static_cast<size_t>(r)].transpose();
  Eigen::SparseMatrix<double> AtA = A.transpose() * A;
  Eigen::MatrixXd AtB = A.transpose() * B;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(AtA);
  if (solver.info() != Eigen::Success)
    throw AlgorithmError("smooth_part_boundaries: factorisation of the " + std::to_string(n) +
                         "-vertex boundary system failed");
  Eigen::MatrixXd X = solver.solve(AtB);
  if (!X.allFinite()) throw AlgorithmError("smooth_part_boundaries: solve produced non-finite positions");
  for (int r = 0; r < n; ++r) res.position.row(unknowns[static_cast<size_t>(r)]) = X.row(r);
  for (int v : hinted)
    res.max_hint_residual = std::max(
        res.max_hint_residual, (res.position.row(v).transpose() - hint[static_cast<size_t>(v)]).norm());
  return res;
}

SmoothedPositions run_smooth(const SmoothOptions& options, const Mesh& S, const Mesh& T,
                             const Segmentation& seg, const PartMapSet& maps) {
  if (maps.parts.size() != seg.parts.size())
    throw InvalidInputError("", "the part maps have " + std::to_string(maps.parts.size()) +
                                    " parts but the segmentation has " +
                                    std::to_string(seg.parts.size()));
  std::vector<PartImages> images(seg.parts.size());
  for (size_t k = 0; k < maps.parts.size(); ++k) {
    const PartMap& pm = maps.parts[k];
    PartImages& pi = images[k];
    for (size_t i = 0; i < pm.vertices.size(); ++i) {
      if (pm.vertices[i] < 0) continue;  // temporary fan vertex
      pi.vertices.push_back(pm.vertices[i]);
      pi.target_face.push_back(pm.target_face[i]);
      pi.bary.push_back(pm.bary[i]);
    }
  }
  // The target's tree is built on another core meanwhile.
  auto tree_future = std::async(std::launch::async, [&T] { return AabbTree(T); });
  EdgeWeights w = mean_value_weights(S.V, S.F);
  normalize_rows(w);
  std::vector<Eigen::Triplet<double>> trips;
  trips.reserve(static_cast<size_t>(w.num_edges()));
  for (int i = 0; i < w.num_vertices(); ++i)
    for (int e = w.offset[static_cast<size_t>(i)]; e < w.offset[static_cast<size_t>(i) + 1]; ++e)
      trips.emplace_back(i, w.neighbor[static_cast<size_t>(e)], w.weight[static_cast<size_t>(e)]);
  Eigen::SparseMatrix<double> W(S.num_vertices(), S.num_vertices());
  W.setFromTriplets(trips.begin(), trips.end());
  const AabbTree tree = tree_future.get();
  SmoothResult r = smooth_part_boundaries(S, T, seg, images, W, options, &tree);
  SmoothedPositions out;
  out.position = r.position;
  out.status.reserve(r.status.size());
  int counts[3] = {0, 0, 0};
  for (SmoothStatus s : r.status) {
    out.status.push_back(static_cast<int>(s));
    ++counts[static_cast<int>(s)];
  }
  out.source_vertices = S.num_vertices();
  out.source_faces = S.num_faces();
  out.target_vertices = T.num_vertices();
  out.target_faces = T.num_faces();
  out.stats = {{"part_image_vertices", counts[0]},
               {"blended_vertices", counts[1]},
               {"filled_vertices", counts[2]},
               {"regions", r.regions},
               {"max_hint_residual", r.max_hint_residual}};
  log_info("smooth: " + std::to_string(counts[1]) + " blended and " + std::to_string(counts[2]) +
           " filled vertices in " + std::to_string(r.regions) + " regions");
  return out;
}

}  // namespace xparam
