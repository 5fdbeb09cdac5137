#include "common/geodesic_distance.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <queue>
#include <thread>

#include "common/errors.h"

namespace xparam {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kCotLimit = 1e4;  // clamp for (near-)degenerate faces
constexpr double kOnEdge = 1e-9;   // barycentric coordinate treated as 0
constexpr double kCalibrationInner = 2.0, kCalibrationOuter = 4.0;  // heat offset annulus (h)

// Exact shortest path between a (in face fa) and b (in face fb) inside the two faces, which share
// the edge p-q: unfold fb into fa's plane; straight if the segment crosses p-q, else via p or q.
double unfolded_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                         const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
  const Eigen::Vector3d pq = q - p;
  const double len = pq.norm();
  const double via = std::min((a - p).norm() + (b - p).norm(), (a - q).norm() + (b - q).norm());
  if (!(len > 0.0)) return via;
  const Eigen::Vector3d e = pq / len;
  const double xa = (a - p).dot(e), xb = (b - p).dot(e);
  const double ya = (a - p - xa * e).norm(), yb = -(b - p - xb * e).norm();
  if (!(ya - yb > 0.0)) return via;
  const double x = xa + (xb - xa) * ya / (ya - yb);
  if (x < 0.0 || x > len) return via;
  return std::hypot(xa - xb, ya - yb);
}

// Runs fn(i) for i in [0, n) on `threads` threads (0: all cores), dynamic scheduling. Callers
// write results by index only, so the output does not depend on the schedule.
template <typename Fn>
void parallel_for(int n, int threads, const Fn& fn) {
  int nt = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  nt = std::max(1, std::min(nt, n));
  if (nt <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < nt; ++t)
    pool.emplace_back([&]() {
      for (int i = next++; i < n; i = next++) fn(i);
    });
  for (auto& th : pool) th.join();
}

// Per-thread Dijkstra scratch: distances stay +inf between searches (touched entries reset).
struct Workspace {
  std::vector<double> dist;
  std::vector<int> touched;
  std::vector<std::pair<double, int>> heap;
  void ensure(size_t n) {
    if (dist.size() < n) dist.resize(n, kInf);
  }
  void reset() {
    for (int i : touched) dist[static_cast<size_t>(i)] = kInf;
    touched.clear();
    heap.clear();
  }
};
Workspace& workspace() {
  thread_local Workspace ws;
  return ws;
}

using Triplets = std::vector<Eigen::Triplet<double>>;

// Area of a triangle from its edge lengths (Kahan's stable Heron formula).
double heron(double a, double b, double c) {
  if (a < b) std::swap(a, b);
  if (a < c) std::swap(a, c);
  if (b < c) std::swap(b, c);
  const double q = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
  return q > 0.0 ? 0.25 * std::sqrt(q) : 0.0;
}

// Cotangent of the angle opposite side c in a triangle with sides a, b, c.
double cot_opposite(double a, double b, double c) {
  const double area = heron(a, b, c);
  const double num = a * a + b * b - c * c;
  if (!(area > 0.0)) return num >= 0.0 ? kCotLimit : -kCotLimit;
  return std::clamp(num / (4.0 * area), -kCotLimit, kCotLimit);
}

// Intrinsic triangulation with the same vertices as a mesh (halfedges with edge lengths),
// flipped to intrinsic Delaunay (Bobenko & Springborn 2007): every edge has non-negative
// cotangent weight, so the cotangent Laplacian is an M-matrix.
struct IntrinsicTriangulation {
  std::vector<int> next, twin, tail, face, edge;  // per halfedge
  std::vector<int> face_he;                       // per face: one halfedge
  std::vector<double> length;                     // per edge
  int flips = 0;

  IntrinsicTriangulation(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
    const int nf = static_cast<int>(F.rows());
    const size_t nh = static_cast<size_t>(3 * nf);
    next.resize(nh);
    twin.assign(nh, -1);
    tail.resize(nh);
    face.resize(nh);
    edge.assign(nh, -1);
    face_he.resize(static_cast<size_t>(nf));
    std::map<std::pair<int, int>, int> open;  // (from, to) -> halfedge, not yet twinned
    for (int f = 0; f < nf; ++f) {
      face_he[static_cast<size_t>(f)] = 3 * f;
      for (int k = 0; k < 3; ++k) {
        const int h = 3 * f + k;
        next[static_cast<size_t>(h)] = 3 * f + (k + 1) % 3;
        tail[static_cast<size_t>(h)] = F(f, k);
        face[static_cast<size_t>(h)] = f;
        const int a = F(f, k), b = F(f, (k + 1) % 3);
        auto it = open.find({b, a});
        if (it != open.end()) {
          twin[static_cast<size_t>(h)] = it->second;
          twin[static_cast<size_t>(it->second)] = h;
          edge[static_cast<size_t>(h)] = edge[static_cast<size_t>(it->second)];
          open.erase(it);
        } else {
          edge[static_cast<size_t>(h)] = static_cast<int>(length.size());
          length.push_back((V.row(a) - V.row(b)).norm());
          open[{a, b}] = h;
        }
      }
    }
  }
  double len(int h) const { return length[static_cast<size_t>(edge[static_cast<size_t>(h)])]; }
  int nx(int h) const { return next[static_cast<size_t>(h)]; }
  // Cotangent of the angle opposite halfedge h in its face.
  double cot_at(int h) const { return cot_opposite(len(nx(h)), len(nx(nx(h))), len(h)); }
  bool delaunay(int h) const {
    const int t = twin[static_cast<size_t>(h)];
    if (t < 0) return true;
    return cot_at(h) + cot_at(t) >= -1e-10;
  }
  void flip(int h0) {
    const int h1 = nx(h0), h2 = nx(h1);
    const int t0 = twin[static_cast<size_t>(h0)], t1 = nx(t0), t2 = nx(t1);
    const int f0 = face[static_cast<size_t>(h0)], f1 = face[static_cast<size_t>(t0)];
    const int k = tail[static_cast<size_t>(h2)], l = tail[static_cast<size_t>(t2)];
    // Unfold the quad: i = (0, 0), j = (c, 0), k above, l below.
    const double c = len(h0);
    const double xk = (c * c + len(h2) * len(h2) - len(h1) * len(h1)) / (2 * c);
    const double yk = std::sqrt(std::max(0.0, len(h2) * len(h2) - xk * xk));
    const double xl = (c * c + len(t1) * len(t1) - len(t2) * len(t2)) / (2 * c);
    const double yl = -std::sqrt(std::max(0.0, len(t1) * len(t1) - xl * xl));
    length[static_cast<size_t>(edge[static_cast<size_t>(h0)])] = std::hypot(xk - xl, yk - yl);
    tail[static_cast<size_t>(h0)] = l;
    tail[static_cast<size_t>(t0)] = k;
    auto link = [&](int a, int b, int cc, int f) {
      next[static_cast<size_t>(a)] = b;
      next[static_cast<size_t>(b)] = cc;
      next[static_cast<size_t>(cc)] = a;
      face[static_cast<size_t>(a)] = face[static_cast<size_t>(b)] = face[static_cast<size_t>(cc)] =
          f;
    };
    link(h0, h2, t1, f0);
    link(t0, t2, h1, f1);
    face_he[static_cast<size_t>(f0)] = h0;
    face_he[static_cast<size_t>(f1)] = t0;
    ++flips;
  }
  void make_delaunay() {
    const int ne = static_cast<int>(length.size());
    std::vector<int> rep(static_cast<size_t>(ne), -1);  // edge -> a halfedge
    for (size_t h = 0; h < edge.size(); ++h)
      if (rep[static_cast<size_t>(edge[h])] < 0)
        rep[static_cast<size_t>(edge[h])] = static_cast<int>(h);
    std::vector<int> queue(rep.begin(), rep.end());
    std::vector<char> queued(static_cast<size_t>(ne), 1);
    const long long max_flips = 100LL * ne + 1000;
    for (size_t q = 0; q < queue.size() && flips < max_flips; ++q) {
      const int h = queue[q];
      queued[static_cast<size_t>(edge[static_cast<size_t>(h)])] = 0;
      if (delaunay(h)) continue;
      const int around[4] = {nx(h), nx(nx(h)), nx(twin[static_cast<size_t>(h)]),
                             nx(nx(twin[static_cast<size_t>(h)]))};
      flip(h);
      for (int a : around) {
        const int e = edge[static_cast<size_t>(a)];
        if (!queued[static_cast<size_t>(e)]) {
          queued[static_cast<size_t>(e)] = 1;
          queue.push_back(a);
        }
      }
    }
  }
};

}  // namespace

GeodesicDistance::~GeodesicDistance() = default;

GeodesicDistance::GeodesicDistance(const Mesh& mesh, const GeodesicOptions& options)
    : options_(options), V_(mesh.V), F_(mesh.F) {
  const int nv = num_vertices(), nf = num_faces();
  if (nv < 4 || nf < 4) throw AlgorithmError("GeodesicDistance: mesh too small");
  if (options_.steiner_points < 0) options_.steiner_points = 0;
  // Unique edges, in order of first appearance (deterministic).
  std::vector<std::vector<std::pair<int, int>>> adj(static_cast<size_t>(nv));  // (other, edge)
  face_edges_.resize(nf, 3);
  double edge_sum = 0.0;
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      int a = F_(f, k), b = F_(f, (k + 1) % 3);
      if (a > b) std::swap(a, b);
      int e = -1;
      for (const auto& oe : adj[static_cast<size_t>(a)])
        if (oe.first == b) e = oe.second;
      if (e < 0) {
        e = static_cast<int>(edge_vertices_.size());
        edge_vertices_.push_back({a, b});
        edge_faces_.push_back({f, -1});
        adj[static_cast<size_t>(a)].push_back({b, e});
        edge_sum += (V_.row(a) - V_.row(b)).norm();
      } else if (edge_faces_[static_cast<size_t>(e)][1] < 0) {
        edge_faces_[static_cast<size_t>(e)][1] = f;
      }
      face_edges_(f, k) = e;
    }
  }
  h_ = edge_sum / static_cast<double>(edge_vertices_.size());
  if (!(h_ > 0.0)) throw AlgorithmError("GeodesicDistance: all edges have zero length");

  // The heat method runs on the intrinsic Delaunay triangulation of the mesh (same vertices,
  // same surface, edges flipped intrinsically): its cotangent Laplacian L is an M-matrix, so the
  // triangular solves never cancel and the exponentially small heat far from the source
  // (~exp(-d / sqrt(t))) keeps full relative precision. With the extrinsic cotangent Laplacian
  // of meshes with obtuse triangles the far-field heat is round-off and distances beyond ~20 h
  // came out below the Euclidean ones.
  IntrinsicTriangulation tri(V_, F_);
  tri.make_delaunay();
  intrinsic_flips_ = tri.flips;
  heat_vertex_.resize(nf, 3);
  heat_layout_.resize(nf, 3);
  heat_cot_.resize(nf, 3);
  heat_area_.resize(nf);
  Triplets lt, mt;
  lt.reserve(static_cast<size_t>(12 * nf));
  for (int f = 0; f < nf; ++f) {
    const int h0 = tri.face_he[static_cast<size_t>(f)], h1 = tri.nx(h0), h2 = tri.nx(h1);
    const int hs[3] = {h0, h1, h2};
    for (int k = 0; k < 3; ++k) heat_vertex_(f, k) = tri.tail[static_cast<size_t>(hs[k])];
    // 2D layout: corner 0 at the origin, corner 1 on the x axis, corner 2 above.
    const double l01 = tri.len(h0), l12 = tri.len(h1), l20 = tri.len(h2);
    const double x2 = l01 > 0.0 ? (l01 * l01 + l20 * l20 - l12 * l12) / (2 * l01) : 0.0;
    const double y2 = std::sqrt(std::max(0.0, l20 * l20 - x2 * x2));
    heat_layout_.row(f) << l01, x2, y2;
    heat_area_[f] = heron(l01, l12, l20);
    heat_cot_(f, 0) = cot_opposite(l01, l20, l12);
    heat_cot_(f, 1) = cot_opposite(l01, l12, l20);
    heat_cot_(f, 2) = cot_opposite(l12, l20, l01);
    for (int k = 0; k < 3; ++k) {
      const int i = heat_vertex_(f, (k + 1) % 3), j = heat_vertex_(f, (k + 2) % 3);
      const double w = 0.5 * heat_cot_(f, k);
      lt.emplace_back(i, j, -w);
      lt.emplace_back(j, i, -w);
      lt.emplace_back(i, i, w);
      lt.emplace_back(j, j, w);
      mt.emplace_back(heat_vertex_(f, k), heat_vertex_(f, k), heat_area_[f] / 3.0);
    }
  }
  Eigen::SparseMatrix<double> L(nv, nv), M(nv, nv);
  L.setFromTriplets(lt.begin(), lt.end());
  M.setFromTriplets(mt.begin(), mt.end());
  const double t = options_.heat_time_factor * h_ * h_;
  Eigen::SparseMatrix<double> A = M + t * L;
  heat_solver_.compute(A);
  if (heat_solver_.info() != Eigen::Success)
    throw AlgorithmError("GeodesicDistance: heat system factorisation failed");
  // Poisson system with vertex 0 removed (pinned to 0): SPD for a connected mesh.
  Triplets pt;
  pt.reserve(static_cast<size_t>(L.nonZeros()));
  for (int c = 0; c < L.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, c); it; ++it)
      if (it.row() > 0 && it.col() > 0) pt.emplace_back(it.row() - 1, it.col() - 1, it.value());
  Eigen::SparseMatrix<double> P(nv - 1, nv - 1);
  P.setFromTriplets(pt.begin(), pt.end());
  poisson_solver_.compute(P);
  if (poisson_solver_.info() != Eigen::Success)
    throw AlgorithmError("GeodesicDistance: Poisson factorisation failed (mesh not connected?)");
  {
    Eigen::VectorXd d = poisson_solver_.vectorD();
    if (d.minCoeff() <= 0.0)
      throw AlgorithmError("GeodesicDistance: Laplacian is singular (mesh not connected?)");
  }

  // Vertex -> faces.
  vertex_face_offset_.assign(static_cast<size_t>(nv + 1), 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++vertex_face_offset_[static_cast<size_t>(F_(f, k) + 1)];
  for (int v = 0; v < nv; ++v)
    vertex_face_offset_[static_cast<size_t>(v + 1)] += vertex_face_offset_[static_cast<size_t>(v)];
  vertex_faces_.resize(static_cast<size_t>(3 * nf));
  {
    std::vector<int> fill(vertex_face_offset_.begin(), vertex_face_offset_.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k)
        vertex_faces_[static_cast<size_t>(fill[static_cast<size_t>(F_(f, k))]++)] = f;
  }
  // Steiner node positions.
  const int ks = options_.steiner_points;
  node_position_.resize(static_cast<size_t>(nv) + edge_vertices_.size() * static_cast<size_t>(ks));
  for (int v = 0; v < nv; ++v) node_position_[static_cast<size_t>(v)] = V_.row(v).transpose();
  for (size_t e = 0; e < edge_vertices_.size(); ++e) {
    const Eigen::Vector3d a = V_.row(edge_vertices_[e][0]), b = V_.row(edge_vertices_[e][1]);
    for (int j = 0; j < ks; ++j)
      node_position_[static_cast<size_t>(nv) + e * static_cast<size_t>(ks) +
                     static_cast<size_t>(j)] =
          a + (b - a) * (static_cast<double>(j + 1) / (ks + 1));
  }
}

Eigen::Vector3d GeodesicDistance::position(const SurfacePoint& p) const {
  return p.bary[0] * V_.row(F_(p.face, 0)).transpose() +
         p.bary[1] * V_.row(F_(p.face, 1)).transpose() +
         p.bary[2] * V_.row(F_(p.face, 2)).transpose();
}

double GeodesicDistance::interpolate(const Eigen::VectorXd& d, const SurfacePoint& p) const {
  return p.bary[0] * d[F_(p.face, 0)] + p.bary[1] * d[F_(p.face, 1)] + p.bary[2] * d[F_(p.face, 2)];
}

SurfacePoint GeodesicDistance::vertex_point(int v) const {
  SurfacePoint p;
  p.face = vertex_faces_[static_cast<size_t>(vertex_face_offset_[static_cast<size_t>(v)])];
  for (int k = 0; k < 3; ++k)
    if (F_(p.face, k) == v) p.bary = Eigen::Vector3d::Unit(k);
  return p;
}

Eigen::VectorXd GeodesicDistance::heat_distances(const SurfacePoint& source) const {
  const int nv = num_vertices(), nf = num_faces();
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(nv);
  for (int k = 0; k < 3; ++k) delta[F_(source.face, k)] += source.bary[k];
  const Eigen::VectorXd u = heat_solver_.solve(delta);
  Eigen::VectorXd div = Eigen::VectorXd::Zero(nv);
  for (int f = 0; f < nf; ++f) {
    const double area = heat_area_[f];
    if (!(area > 0.0)) continue;
    const int i[3] = {heat_vertex_(f, 0), heat_vertex_(f, 1), heat_vertex_(f, 2)};
    const Eigen::Vector2d x[3] = {Eigen::Vector2d(0.0, 0.0),
                                  Eigen::Vector2d(heat_layout_(f, 0), 0.0),
                                  Eigen::Vector2d(heat_layout_(f, 1), heat_layout_(f, 2))};
    // grad u = 1 / (2 A) sum_k u_k perp(e_k), e_k the edge opposite corner k (counter-clockwise).
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d e = x[(k + 2) % 3] - x[(k + 1) % 3];
      g += u[i[k]] * Eigen::Vector2d(-e.y(), e.x());
    }
    g /= 2.0 * area;
    const double gn = g.norm();
    if (!(gn > 0.0) || !std::isfinite(gn)) continue;
    const Eigen::Vector2d X = -g / gn;
    for (int k = 0; k < 3; ++k) {
      const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      div[i[k]] += 0.5 * (heat_cot_(f, k2) * (x[k1] - x[k]).dot(X) +
                          heat_cot_(f, k1) * (x[k2] - x[k]).dot(X));
    }
  }
  // L phi = -div X, with phi(0) = 0.
  const Eigen::VectorXd rhs = -div.tail(nv - 1);
  Eigen::VectorXd phi(nv);
  phi[0] = 0.0;
  phi.tail(nv - 1) = poisson_solver_.solve(rhs);
  // The additive constant: phi is smoothed near the source (over about sqrt(t)), so instead of
  // phi(source) = 0 match the Steiner-graph distances on the annulus [2h, 4h] (in the mean).
  // On a sphere this divides the far-field error by 2 to 4.
  const Eigen::VectorXd near = steiner_distances(source, kCalibrationOuter * h_);
  double sum = 0.0;
  int count = 0;
  for (int v = 0; v < nv; ++v)
    if (near[v] >= kCalibrationInner * h_ && near[v] <= kCalibrationOuter * h_) {
      sum += phi[v] - near[v];
      ++count;
    }
  phi.array() -= count >= 6 ? sum / count : interpolate(phi, source);
  return phi.cwiseMax(0.0);
}

void GeodesicDistance::point_faces(const SurfacePoint& p, std::vector<int>& faces) const {
  faces.clear();
  int zeros = 0, nonzero = -1, zero = -1;
  for (int k = 0; k < 3; ++k) {
    if (p.bary[k] <= kOnEdge) {
      ++zeros;
      zero = k;
    } else {
      nonzero = k;
    }
  }
  if (zeros >= 2 && nonzero >= 0) {  // at a vertex: all its faces
    const int v = F_(p.face, nonzero);
    for (int s = vertex_face_offset_[static_cast<size_t>(v)];
         s < vertex_face_offset_[static_cast<size_t>(v + 1)]; ++s)
      faces.push_back(vertex_faces_[static_cast<size_t>(s)]);
    return;
  }
  faces.push_back(p.face);
  if (zeros == 1) {  // on the edge opposite corner `zero`: also the face across it
    const int e = face_edges_(p.face, (zero + 1) % 3);
    for (int f : edge_faces_[static_cast<size_t>(e)])
      if (f >= 0 && f != p.face) faces.push_back(f);
  }
}

double GeodesicDistance::steiner_search(const SurfacePoint& a, const SurfacePoint* b,
                                        double max_distance, Eigen::VectorXd* per_vertex) const {
  const int nv = num_vertices();
  const int ks = options_.steiner_points;
  Workspace& ws = workspace();
  ws.ensure(node_position_.size());
  std::vector<int> src_faces, dst_faces;
  point_faces(a, src_faces);
  const Eigen::Vector3d pa = position(a);
  Eigen::Vector3d pb = Eigen::Vector3d::Zero();
  double best = kInf;
  if (b) {
    point_faces(*b, dst_faces);
    pb = position(*b);
    for (int f : src_faces)
      if (std::find(dst_faces.begin(), dst_faces.end(), f) != dst_faces.end())
        best = (pa - pb).norm();
    // Faces around a shared vertex: exact inside the unfolded fan.
    for (int fs : src_faces)
      for (int ft : dst_faces)
        if (fs != ft)
          for (int k = 0; k < 3; ++k)
            for (int l = 0; l < 3; ++l)
              if (F_(fs, k) == F_(ft, l))
                best = std::min(best, fan_distance(pa, fs, pb, ft, F_(fs, k)));
    // Neighbouring faces: exact by unfolding across the shared edge.
    for (int fs : src_faces)
      for (int k = 0; k < 3; ++k) {
        const int e = face_edges_(fs, k);
        for (int ft : edge_faces_[static_cast<size_t>(e)])
          if (ft >= 0 && ft != fs &&
              std::find(dst_faces.begin(), dst_faces.end(), ft) != dst_faces.end())
            best = std::min(
                best, unfolded_distance(
                          pa, pb, V_.row(edge_vertices_[static_cast<size_t>(e)][0]).transpose(),
                          V_.row(edge_vertices_[static_cast<size_t>(e)][1]).transpose()));
      }
  }
  auto greater = [](const std::pair<double, int>& x, const std::pair<double, int>& y) {
    return x > y;
  };
  auto relax = [&](int node, double d) {
    double& cur = ws.dist[static_cast<size_t>(node)];
    if (d < cur) {
      if (cur == kInf) ws.touched.push_back(node);
      cur = d;
      ws.heap.emplace_back(d, node);
      std::push_heap(ws.heap.begin(), ws.heap.end(), greater);
    }
  };
  // Calls fn(node) for every node on the boundary of face f.
  auto for_face_nodes = [&](int f, const auto& fn) {
    for (int k = 0; k < 3; ++k) fn(F_(f, k));
    for (int k = 0; k < 3; ++k) {
      const int base = nv + face_edges_(f, k) * ks;
      for (int j = 0; j < ks; ++j) fn(base + j);
    }
  };
  for (int f : src_faces)
    for_face_nodes(f,
                   [&](int w) { relax(w, (node_position_[static_cast<size_t>(w)] - pa).norm()); });
  while (!ws.heap.empty()) {
    std::pop_heap(ws.heap.begin(), ws.heap.end(), greater);
    const auto [d, u] = ws.heap.back();
    ws.heap.pop_back();
    if (d > ws.dist[static_cast<size_t>(u)]) continue;  // stale entry
    if (d >= best || d > max_distance) break;
    const Eigen::Vector3d& pu = node_position_[static_cast<size_t>(u)];
    // Faces around node u.
    const int* fb;
    const int* fe;
    int two[2];
    if (u < nv) {
      fb = vertex_faces_.data() + vertex_face_offset_[static_cast<size_t>(u)];
      fe = vertex_faces_.data() + vertex_face_offset_[static_cast<size_t>(u + 1)];
    } else {
      const auto& ef = edge_faces_[static_cast<size_t>((u - nv) / ks)];
      two[0] = ef[0];
      two[1] = ef[1];
      fb = two;
      fe = two + (ef[1] >= 0 ? 2 : 1);
    }
    for (const int* it = fb; it != fe; ++it) {
      const int f = *it;
      if (b && std::find(dst_faces.begin(), dst_faces.end(), f) != dst_faces.end())
        best = std::min(best, d + (pb - pu).norm());
      for_face_nodes(f, [&](int w) {
        if (w != u) relax(w, d + (node_position_[static_cast<size_t>(w)] - pu).norm());
      });
    }
  }
  if (per_vertex) {
    per_vertex->resize(nv);
    for (int v = 0; v < nv; ++v) {
      const double d = ws.dist[static_cast<size_t>(v)];
      (*per_vertex)[v] = d <= max_distance ? d : kInf;
    }
  }
  ws.reset();
  return best <= max_distance ? best : kInf;
}

double GeodesicDistance::fan_distance(const Eigen::Vector3d& a, int fa, const Eigen::Vector3d& b,
                                      int fb, int v) const {
  const Eigen::Vector3d pv = V_.row(v).transpose();
  const double ra = (a - pv).norm(), rb = (b - pv).norm();
  double best = ra + rb;  // through the vertex: always a surface path
  if (!(ra > 0.0) || !(rb > 0.0)) return best;
  auto corner = [&](int f) {
    for (int k = 0; k < 3; ++k)
      if (F_(f, k) == v) return k;
    return -1;
  };
  auto angle = [](const Eigen::Vector3d& x, const Eigen::Vector3d& y) {
    return std::atan2(x.cross(y).norm(), x.dot(y));
  };
  for (int dir = 1; dir <= 2; ++dir) {
    // Walk around v from fa, leaving each face through its edge (v, F(f, k + dir)).
    int f = fa;
    int k = corner(f);
    Eigen::Vector3d entry = V_.row(F_(f, (k + 3 - dir) % 3)).transpose() - pv;  // entry ray
    const double phi_a = angle(entry, a - pv);
    double theta = 0.0;                           // angle of the current face's entry ray
    std::vector<std::pair<double, double>> rays;  // crossed rays: (angle, edge length)
    for (int step = 0; step < 64; ++step) {
      const int w = F_(f, (k + dir) % 3);
      const Eigen::Vector3d exit = V_.row(w).transpose() - pv;
      if (f == fb) {
        const double phi_b = theta + angle(entry, b - pv);
        const double span = phi_b - phi_a;
        if (span >= M_PI) break;  // shortest path in this fan goes through v
        const Eigen::Vector2d A(ra * std::cos(phi_a), ra * std::sin(phi_a));
        const Eigen::Vector2d B(rb * std::cos(phi_b), rb * std::sin(phi_b));
        bool inside = true;
        for (const auto& ray : rays) {
          const Eigen::Vector2d d(std::cos(ray.first), std::sin(ray.first));
          // A + s (B - A) = t d  =>  t = cross(A, B - A) / cross(d, B - A).
          const Eigen::Vector2d ab = B - A;
          const double den = d.x() * ab.y() - d.y() * ab.x();
          const double t = (A.x() * ab.y() - A.y() * ab.x()) / den;
          if (!(t >= 0.0 && t <= ray.second)) inside = false;
        }
        if (inside) best = std::min(best, (A - B).norm());
        break;
      }
      theta += angle(entry, exit);
      rays.push_back({theta, exit.norm()});
      // The face across edge (v, w).
      const auto& ef = edge_faces_[static_cast<size_t>(face_edges_(f, dir == 1 ? k : (k + 2) % 3))];
      const int next = ef[0] == f ? ef[1] : ef[0];
      if (next < 0 || next == fa) break;
      f = next;
      k = corner(f);
      if (k < 0) break;
      entry = exit;
      if (F_(f, (k + 3 - dir) % 3) != w) break;  // inconsistent orientation: give up
    }
  }
  return best;
}

double GeodesicDistance::steiner_distance(const SurfacePoint& a, const SurfacePoint& b,
                                          double max_distance) const {
  return steiner_search(a, &b, max_distance, nullptr);
}

Eigen::VectorXd GeodesicDistance::steiner_distances(const SurfacePoint& source,
                                                    double max_distance) const {
  Eigen::VectorXd out;
  steiner_search(source, nullptr, max_distance, &out);
  return out;
}

std::vector<double> GeodesicDistance::pair_distances(
    const std::vector<std::pair<SurfacePoint, SurfacePoint>>& pairs, GeodesicStats* stats) const {
  const int n = static_cast<int>(pairs.size());
  std::vector<double> out(static_cast<size_t>(n), kInf);
  std::vector<double> chord(static_cast<size_t>(n));
  // A Steiner search to distance r costs ~ (r / h)^2, a heat solve ~ #V: beyond
  // 0.1 sqrt(#V) edge lengths the heat method is cheaper.
  const double near =
      std::min(options_.near_radius, 0.1 * std::sqrt(static_cast<double>(num_vertices()))) * h_;
  parallel_for(n, options_.threads, [&](int k) {
    const auto& pr = pairs[static_cast<size_t>(k)];
    chord[static_cast<size_t>(k)] = (position(pr.first) - position(pr.second)).norm();
    if (chord[static_cast<size_t>(k)] <= near)
      out[static_cast<size_t>(k)] = steiner_distance(pr.first, pr.second, 2.0 * near);
  });
  // The rest by the heat method. Key of a point: its vertex if it is one, else face + bary.
  using Key = std::pair<int, std::array<double, 3>>;
  auto key_of = [&](const SurfacePoint& p) -> Key {
    for (int k = 0; k < 3; ++k)
      if (p.bary[k] >= 1.0 - 1e-12) return {F_(p.face, k), {-1.0, -1.0, -1.0}};
    return {p.face, {p.bary[0], p.bary[1], p.bary[2]}};
  };
  std::map<Key, std::vector<int>> by_point;  // key -> far pairs with that end point
  std::vector<int> far;
  for (int k = 0; k < n; ++k) {
    if (out[static_cast<size_t>(k)] < kInf) continue;
    far.push_back(k);
    const Key ka = key_of(pairs[static_cast<size_t>(k)].first);
    const Key kb = key_of(pairs[static_cast<size_t>(k)].second);
    by_point[ka].push_back(k);
    if (kb != ka) by_point[kb].push_back(k);
  }
  // Greedy cover: the point shared by most unassigned pairs becomes a heat source first.
  struct Group {
    SurfacePoint source;
    std::vector<int> pairs;
  };
  std::vector<Group> groups;
  {
    std::vector<std::pair<int, const Key*>> order;
    for (const auto& kv : by_point)
      order.push_back({-static_cast<int>(kv.second.size()), &kv.first});
    std::stable_sort(order.begin(), order.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    std::vector<char> assigned(static_cast<size_t>(n), 0);
    for (const auto& o : order) {
      Group g;
      for (int k : by_point.at(*o.second))
        if (!assigned[static_cast<size_t>(k)]) {
          assigned[static_cast<size_t>(k)] = 1;
          g.pairs.push_back(k);
        }
      if (g.pairs.empty()) continue;
      const auto& pr = pairs[static_cast<size_t>(g.pairs.front())];
      g.source = key_of(pr.first) == *o.second ? pr.first : pr.second;
      groups.push_back(std::move(g));
    }
  }
  parallel_for(static_cast<int>(groups.size()), options_.threads, [&](int gi) {
    const Group& g = groups[static_cast<size_t>(gi)];
    const Eigen::VectorXd phi = heat_distances(g.source);
    const Key ks = key_of(g.source);
    for (int k : g.pairs) {
      const auto& pr = pairs[static_cast<size_t>(k)];
      const SurfacePoint& other = key_of(pr.first) == ks ? pr.second : pr.first;
      out[static_cast<size_t>(k)] =
          std::max(interpolate(phi, other), chord[static_cast<size_t>(k)]);
    }
  });
  if (stats) {
    stats->pairs = n;
    stats->heat_pairs = static_cast<int>(far.size());
    stats->steiner_pairs = n - stats->heat_pairs;
    stats->heat_solves = static_cast<int>(groups.size());
  }
  return out;
}

}  // namespace xparam
