#include "stages/skeletonize/mcf_skeleton.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <ctime>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <sstream>
#include <string>
#include <tuple>

#include "common/cotangent_laplacian.h"
#include "common/errors.h"
#include "common/log.h"
#include "stages/skeletonize/mesh_bvh.h"

namespace xparam {
namespace {

// Process CPU time (the machine may be shared; wall time is noisy).
class CpuClock {
 public:
  CpuClock() : start_(std::clock()) {}
  double seconds() const { return static_cast<double>(std::clock() - start_) / CLOCKS_PER_SEC; }

 private:
  std::clock_t start_;
};

using SpMat = Eigen::SparseMatrix<double>;
using Vec3 = Eigen::Vector3d;

Vec3 to_eigen(const TriMesh::Point& p) { return Vec3(p[0], p[1], p[2]); }
TriMesh::Point to_om(const Vec3& p) { return TriMesh::Point(p[0], p[1], p[2]); }

// ---------------------------------------------------------------------------------------------
// A static kd-tree over points (median splits, leaf buckets, a bounding box per node) for the
// "is any point strictly inside this ball" queries of the shrinking-ball method.
class KdTree {
 public:
  explicit KdTree(const std::vector<Vec3>& points) : pts_(points), idx_(points.size()) {
    std::iota(idx_.begin(), idx_.end(), 0);
    if (!idx_.empty()) build(0, static_cast<int>(idx_.size()));
  }

  // Any point other than `skip` at squared distance below r2 from q (the near side is searched
  // first, so it tends to be a close one), or -1.
  int any_within(const Vec3& q, double r2, int skip) const {
    if (nodes_.empty()) return -1;
    int stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[static_cast<size_t>(stack[--top])];
      if (box_sq_dist(q, n.lo, n.hi) >= r2) continue;
      if (n.left < 0) {
        for (int i = n.begin; i < n.end; ++i) {
          const int id = idx_[static_cast<size_t>(i)];
          if (id != skip && (pts_[static_cast<size_t>(id)] - q).squaredNorm() < r2) return id;
        }
        continue;
      }
      const bool left_first = q[n.axis] < n.split;
      stack[top++] = left_first ? n.right : n.left;
      stack[top++] = left_first ? n.left : n.right;
    }
    return -1;
  }

 private:
  struct Node {
    Vec3 lo, hi;
    int left = -1, right = -1, begin = 0, end = 0, axis = 0;
    double split = 0;
  };
  static constexpr int kLeaf = 8;

  static double box_sq_dist(const Vec3& p, const Vec3& lo, const Vec3& hi) {
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = std::max({lo[k] - p[k], 0.0, p[k] - hi[k]});
      s += d * d;
    }
    return s;
  }

  int build(int b, int e) {
    Node node;
    node.lo = Vec3::Constant(std::numeric_limits<double>::infinity());
    node.hi = -node.lo;
    for (int i = b; i < e; ++i) {
      node.lo = node.lo.cwiseMin(pts_[static_cast<size_t>(idx_[static_cast<size_t>(i)])]);
      node.hi = node.hi.cwiseMax(pts_[static_cast<size_t>(idx_[static_cast<size_t>(i)])]);
    }
    node.begin = b;
    node.end = e;
    const int id = static_cast<int>(nodes_.size());
    nodes_.push_back(node);
    if (e - b <= kLeaf) return id;
    int axis;
    (node.hi - node.lo).maxCoeff(&axis);
    const int m = (b + e) / 2;
    std::nth_element(idx_.begin() + b, idx_.begin() + m, idx_.begin() + e, [&](int x, int y) {
      const double a = pts_[static_cast<size_t>(x)][axis], c = pts_[static_cast<size_t>(y)][axis];
      return a < c || (a == c && x < y);
    });
    const double split = pts_[static_cast<size_t>(idx_[static_cast<size_t>(m)])][axis];
    const int l = build(b, m);
    const int r = build(m, e);
    Node& n = nodes_[static_cast<size_t>(id)];
    n.left = l;
    n.right = r;
    n.axis = axis;
    n.split = split;
    return id;
  }

  const std::vector<Vec3>& pts_;
  std::vector<int> idx_;
  std::vector<Node> nodes_;
};

// Area-weighted outward vertex normals (zero for isolated vertices).
std::vector<Vec3> vertex_normals(const Mesh& mesh) {
  std::vector<Vec3> n(static_cast<size_t>(mesh.num_vertices()), Vec3::Zero());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Vec3 a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
               c = mesh.V.row(mesh.F(f, 2));
    const Vec3 fn = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) n[static_cast<size_t>(mesh.F(f, k))] += fn;
  }
  for (auto& v : n) {
    const double l = v.norm();
    v = l > 0 ? Vec3(v / l) : Vec3::Zero();
  }
  return n;
}

// ---------------------------------------------------------------------------------------------
// Union-find over vertex ids (input vertices first, vertices created by splits appended).
struct UnionFind {
  std::vector<int> parent;
  int add() {
    parent.push_back(static_cast<int>(parent.size()));
    return parent.back();
  }
  int find(int x) {
    while (parent[static_cast<size_t>(x)] != x) {
      parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
      x = parent[static_cast<size_t>(x)];
    }
    return x;
  }
};

double mesh_area(const TriMesh& tm) {
  double a = 0;
  for (auto f : tm.faces()) {
    auto it = tm.cfv_iter(f);
    const Vec3 p0 = to_eigen(tm.point(*it));
    ++it;
    const Vec3 p1 = to_eigen(tm.point(*it));
    ++it;
    const Vec3 p2 = to_eigen(tm.point(*it));
    a += 0.5 * (p1 - p0).cross(p2 - p0).norm();
  }
  return a;
}

// ---------------------------------------------------------------------------------------------
// The contraction of the surface into a meso-skeleton.
class Contraction {
 public:
  Contraction(const Mesh& mesh, const McfOptions& opt) : opt_(opt), tm_(to_openmesh(mesh)) {
    tm_.request_vertex_status();
    tm_.request_edge_status();
    tm_.request_face_status();
    tm_.request_halfedge_status();
    tm_.add_property(rep_);
    tm_.add_property(fixed_);
    diag_ = bbox_diagonal(mesh);
    min_len_ = opt.min_edge_length * diag_;
    area0_ = surface_area(mesh);
    for (auto v : tm_.vertices()) {
      tm_.property(rep_, v) = uf_.add();
      tm_.property(fixed_, v) = 0;
    }
    pole_.assign(uf_.parent.size(), Vec3::Zero());
    has_pole_.assign(uf_.parent.size(), 0);
  }

  // Collapses the input edges shorter than min_edge_length before the first step (the flow
  // would do it after the first step anyway) and returns, per input vertex, whether it is still
  // a vertex of the mesh.
  std::vector<char> precollapse(int num_input) {
    const int nc = collapse_short_edges();
    tm_.garbage_collection();
    log_verbose("mcf: collapsed " + std::to_string(nc) + " short input edges, " +
                std::to_string(tm_.n_vertices()) + " vertices left");
    std::vector<char> alive(static_cast<size_t>(num_input), 0);
    for (auto v : tm_.vertices()) alive[static_cast<size_t>(tm_.property(rep_, v))] = 1;
    return alive;
  }

  // P: medial point per input vertex (rows of input vertices still alive are used).
  void set_poles(const Eigen::MatrixXd& P, const std::vector<char>& valid) {
    for (auto v : tm_.vertices()) {
      const int i = tm_.property(rep_, v);
      has_pole_[static_cast<size_t>(i)] = valid[static_cast<size_t>(i)];
      pole_[static_cast<size_t>(i)] = P.row(i).transpose();
    }
  }

  void run(McfStats* stats) {
    double last_area = area0_;
    int it = 0;
    for (; it < opt_.max_iterations; ++it) {
      CpuClock sw;
      contract_geometry();
      t_solve_ += sw.seconds();
      CpuClock sw2;
      const int nc = collapse_short_edges();
      const int ns = split_flat_triangles();
      tm_.garbage_collection();
      t_remesh_ += sw2.seconds();
      CpuClock sw3;
      const int nfix = detect_degeneracies();
      t_degen_ += sw3.seconds();
      const double area = mesh_area(tm_);
      const double change = std::abs(last_area - area) / area0_;
      {
        std::ostringstream os;
        os << "mcf iteration " << it + 1 << ": " << tm_.n_vertices() << " vertices, area "
           << area / area0_ << " of input, collapsed " << nc << ", split " << ns << ", fixed "
           << nfix << " (" << num_fixed() << " total)";
        log_verbose(os.str());
      }
      last_area = area;
      if (change < opt_.area_tolerance) {
        ++it;
        break;
      }
      if (tm_.n_vertices() <= 4 || num_fixed() == static_cast<int>(tm_.n_vertices())) {
        ++it;
        break;
      }
    }
    {
      std::ostringstream os;
      os << "mcf timing: solve " << t_solve_ << " s, remesh " << t_remesh_ << " s, degeneracies "
         << t_degen_ << " s";
      log_verbose(os.str());
    }
    if (stats) {
      stats->iterations = it;
      stats->meso_vertices = static_cast<int>(tm_.n_vertices());
      stats->fixed_vertices = num_fixed();
      stats->final_area_ratio = last_area / area0_;
    }
  }

  // Meso-skeleton: positions, faces, and for every input vertex its meso-skeleton vertex.
  void export_meso(int num_input, std::vector<Vec3>& P, std::vector<std::array<int, 3>>& F,
                   std::vector<int>& input_to_meso) {
    P.clear();
    F.clear();
    std::vector<int> root_to_meso(uf_.parent.size(), -1);
    for (auto v : tm_.vertices()) {
      P.push_back(to_eigen(tm_.point(v)));
      root_to_meso[static_cast<size_t>(uf_.find(tm_.property(rep_, v)))] = v.idx();
    }
    for (auto f : tm_.faces()) {
      std::array<int, 3> t;
      int k = 0;
      for (auto v : tm_.fv_range(f)) t[static_cast<size_t>(k++)] = v.idx();
      F.push_back(t);
    }
    input_to_meso.resize(static_cast<size_t>(num_input));
    for (int i = 0; i < num_input; ++i) {
      const int m = root_to_meso[static_cast<size_t>(uf_.find(i))];
      if (m < 0) throw AlgorithmError("compute_mcf_skeleton: input vertex lost in the collapse");
      input_to_meso[static_cast<size_t>(i)] = m;
    }
  }

 private:
  int num_fixed() const {
    int n = 0;
    for (auto v : tm_.vertices()) n += tm_.property(fixed_, v) ? 1 : 0;
    return n;
  }

  // One implicit step: least squares [w_L L; w_H I; w_M I] x = [0; w_H x; w_M pole] over the
  // free vertices (frozen ones are constants), via the normal equations.
  void contract_geometry() {
    const int nv = static_cast<int>(tm_.n_vertices());
    Eigen::MatrixXd V(nv, 3);
    for (auto v : tm_.vertices()) V.row(v.idx()) = to_eigen(tm_.point(v)).transpose();
    Eigen::MatrixXi F(static_cast<Eigen::Index>(tm_.n_faces()), 3);
    for (auto f : tm_.faces()) {
      int k = 0;
      for (auto v : tm_.fv_range(f)) F(f.idx(), k++) = v.idx();
    }
    CotangentOptions co;
    co.min_cot = 0.0;
    co.max_cot = opt_.max_cot;
    const Eigen::MatrixXd C = cotangent_angles(V, F, co);
    std::vector<int> col(static_cast<size_t>(nv), -1);
    int nfree = 0;
    for (auto v : tm_.vertices())
      if (!tm_.property(fixed_, v)) col[static_cast<size_t>(v.idx())] = nfree++;
    if (nfree == 0) return;
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(static_cast<size_t>(F.rows()) * 12);
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(nfree, 3);
    auto add = [&](int r, int j, double w) {
      const int cj = col[static_cast<size_t>(j)];
      if (cj >= 0)
        trip.emplace_back(r, cj, w);
      else
        c.row(r) += w * V.row(j);
    };
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
        const double w = opt_.omega_L * C(f, k);
        if (w == 0) continue;
        const int ri = col[static_cast<size_t>(i)], rj = col[static_cast<size_t>(j)];
        if (ri >= 0) {
          add(ri, j, w);
          add(ri, i, -w);
        }
        if (rj >= 0) {
          add(rj, i, w);
          add(rj, j, -w);
        }
      }
    }
    SpMat A(nfree, nfree);
    A.setFromTriplets(trip.begin(), trip.end());
    SpMat N = SpMat(A.transpose()) * A;
    Eigen::MatrixXd rhs = -(A.transpose() * c);
    const double wh2 = opt_.omega_H * opt_.omega_H, wm2 = opt_.omega_M * opt_.omega_M;
    std::vector<Eigen::Triplet<double>> diag;
    diag.reserve(static_cast<size_t>(nfree));
    for (auto v : tm_.vertices()) {
      const int r = col[static_cast<size_t>(v.idx())];
      if (r < 0) continue;
      double d = wh2;
      rhs.row(r) += wh2 * V.row(v.idx());
      const size_t id = static_cast<size_t>(tm_.property(rep_, v));
      if (wm2 > 0 && has_pole_[id]) {
        d += wm2;
        rhs.row(r) += wm2 * pole_[id].transpose();
      }
      diag.emplace_back(r, r, d);
    }
    SpMat D(nfree, nfree);
    D.setFromTriplets(diag.begin(), diag.end());
    N += D;
    Eigen::SimplicialLDLT<SpMat, Eigen::Lower, Eigen::AMDOrdering<int>> solver;
    solver.compute(N);
    if (solver.info() != Eigen::Success)
      throw AlgorithmError("compute_mcf_skeleton: factorization of the contraction system failed");
    const Eigen::MatrixXd X = solver.solve(rhs);
    if (solver.info() != Eigen::Success || !X.allFinite())
      throw AlgorithmError("compute_mcf_skeleton: contraction step produced non-finite positions");
    for (auto v : tm_.vertices()) {
      const int r = col[static_cast<size_t>(v.idx())];
      if (r >= 0) tm_.set_point(v, TriMesh::Point(X(r, 0), X(r, 1), X(r, 2)));
    }
  }

  double sq_len(TriMesh::EdgeHandle e) const {
    auto h = tm_.halfedge_handle(e, 0);
    return (tm_.point(tm_.to_vertex_handle(h)) - tm_.point(tm_.from_vertex_handle(h))).sqrnorm();
  }

  bool should_collapse(TriMesh::EdgeHandle e) const {
    auto h = tm_.halfedge_handle(e, 0);
    auto a = tm_.from_vertex_handle(h), b = tm_.to_vertex_handle(h);
    if (tm_.property(fixed_, a) && tm_.property(fixed_, b)) return false;
    return sq_len(e) < min_len_ * min_len_;
  }

  // Collapses edges shorter than min_edge_length, shortest first (ties: edge index); edges
  // failing the link condition are retried after the others. Returns the number collapsed.
  int collapse_short_edges() {
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
    for (auto e : tm_.edges())
      if (should_collapse(e)) pq.push({sq_len(e), e.idx()});
    std::vector<int> deferred;
    int count = 0;
    removed_ = 0;
    while (true) {
      int round = 0;
      while (!pq.empty()) {
        const auto [key, ei] = pq.top();
        pq.pop();
        auto e = tm_.edge_handle(ei);
        if (tm_.status(e).deleted()) continue;
        if (!should_collapse(e)) continue;
        const double l2 = sq_len(e);
        if (l2 > key) {  // became longer since it was queued: requeue at its new length
          pq.push({l2, ei});
          continue;
        }
        if (tm_.n_vertices() - static_cast<size_t>(removed_) <= 4) return count;
        auto h0 = tm_.halfedge_handle(e, 0), h1 = tm_.halfedge_handle(e, 1);
        auto a = tm_.from_vertex_handle(h0), b = tm_.to_vertex_handle(h0);
        const bool fa = tm_.property(fixed_, a), fb = tm_.property(fixed_, b);
        // The kept vertex is the frozen one, else the one with the smaller index.
        TriMesh::HalfedgeHandle h =
            fa && !fb ? h1 : (fb && !fa ? h0 : (a.idx() < b.idx() ? h1 : h0));
        if (!tm_.is_collapse_ok(h)) {
          if (fa == fb && tm_.is_collapse_ok(tm_.opposite_halfedge_handle(h))) {
            h = tm_.opposite_halfedge_handle(h);
          } else {
            deferred.push_back(ei);
            continue;
          }
        }
        auto from = tm_.from_vertex_handle(h), to = tm_.to_vertex_handle(h);
        const Vec3 pf = to_eigen(tm_.point(from)), pt = to_eigen(tm_.point(to));
        const bool ff = tm_.property(fixed_, from), ft = tm_.property(fixed_, to);
        const Vec3 p = ft ? pt : (ff ? pf : Vec3(0.5 * (pf + pt)));
        // Keep the pole closer to the new position (a merged vertex stays attracted medially).
        const size_t idf = static_cast<size_t>(tm_.property(rep_, from));
        const size_t idt = static_cast<size_t>(tm_.property(rep_, to));
        if (has_pole_[idf]) {
          const Vec3 qf = pole_[idf], qt = pole_[idt];
          if (!has_pole_[idt] || (qf - p).squaredNorm() < (qt - p).squaredNorm()) {
            pole_[idt] = qf;
            has_pole_[idt] = 1;
          }
        }
        uf_.parent[static_cast<size_t>(tm_.property(rep_, from))] = tm_.property(rep_, to);
        tm_.property(fixed_, to) = ff || ft;
        tm_.collapse(h);
        tm_.set_point(to, to_om(p));
        ++removed_;
        ++count;
        ++round;
        for (auto oe : tm_.ve_range(to))
          if (should_collapse(oe)) pq.push({sq_len(oe), oe.idx()});
      }
      if (round == 0 || deferred.empty()) break;
      for (int ei : deferred) {
        auto e = tm_.edge_handle(ei);
        if (!tm_.status(e).deleted() && should_collapse(e)) pq.push({sq_len(e), ei});
      }
      deferred.clear();
    }
    return count;
  }

  // Cosine of the angle at the vertex opposite halfedge h (in its face); 2 for degenerate
  // triangles and boundary halfedges (never split).
  double opposite_cos(TriMesh::HalfedgeHandle h) const {
    if (tm_.is_boundary(h)) return 2;
    const Vec3 a = to_eigen(tm_.point(tm_.from_vertex_handle(h)));
    const Vec3 b = to_eigen(tm_.point(tm_.to_vertex_handle(h)));
    const Vec3 k = to_eigen(tm_.point(tm_.to_vertex_handle(tm_.next_halfedge_handle(h))));
    const Vec3 u = a - k, v = b - k;
    const double lu2 = u.squaredNorm(), lv2 = v.squaredNorm();
    const double eps2 = 1e-24 * diag_ * diag_;
    if (lu2 < eps2 || lv2 < eps2 || (a - b).squaredNorm() < eps2) return 2;
    return u.dot(v) / std::sqrt(lu2 * lv2);
  }

  // Splits edges whose two opposite angles exceed max_triangle_angle at the projection of the
  // more obtuse opposite vertex. Repeats until none is left (bounded). Returns the count.
  int split_flat_triangles() {
    // angle >= alpha  <=>  cos(angle) <= cos(alpha)
    const double cos_alpha = std::cos(opt_.max_triangle_angle * M_PI / 180.0);
    int total = 0;
    for (int round = 0; round < 20; ++round) {
      std::vector<int> cand;
      for (auto e : tm_.edges()) {
        if (tm_.status(e).deleted()) continue;
        if (opposite_cos(tm_.halfedge_handle(e, 0)) <= cos_alpha &&
            opposite_cos(tm_.halfedge_handle(e, 1)) <= cos_alpha)
          cand.push_back(e.idx());
      }
      if (cand.empty()) break;
      int count = 0;
      for (int ei : cand) {
        auto e = tm_.edge_handle(ei);
        auto h0 = tm_.halfedge_handle(e, 0), h1 = tm_.halfedge_handle(e, 1);
        const double c0 = opposite_cos(h0), c1 = opposite_cos(h1);
        if (c0 > cos_alpha || c1 > cos_alpha) continue;
        const auto hk = c0 <= c1 ? h0 : h1;
        const Vec3 s = to_eigen(tm_.point(tm_.from_vertex_handle(h0)));
        const Vec3 t = to_eigen(tm_.point(tm_.to_vertex_handle(h0)));
        const Vec3 k = to_eigen(tm_.point(tm_.to_vertex_handle(tm_.next_halfedge_handle(hk))));
        const Vec3 st = t - s;
        const double u = std::clamp((k - s).dot(st) / st.squaredNorm(), 0.05, 0.95);
        auto nv = tm_.split(e, to_om(s + u * st));
        tm_.property(rep_, nv) = uf_.add();
        tm_.property(fixed_, nv) = 0;
        pole_.push_back(Vec3::Zero());
        has_pole_.push_back(0);
        ++count;
      }
      total += count;
      if (count == 0) break;
    }
    return total;
  }

  // Freezes vertices whose geodesic disk of radius min_edge_length is not a topological disk
  // (Euler characteristic != 1): they have reached the skeleton. Returns the count.
  int detect_degeneracies() {
    const size_t nv = tm_.n_vertices();
    std::vector<int> mark(nv, -1);
    std::vector<int> ring;
    std::vector<TriMesh::VertexHandle> queue;
    std::vector<char> newly(nv, 0);
    int count = 0;
    for (auto root : tm_.vertices()) {
      if (tm_.property(fixed_, root)) continue;
      const int stamp = root.idx();
      const Vec3 pr = to_eigen(tm_.point(root));
      queue.clear();
      queue.push_back(root);
      mark[static_cast<size_t>(root.idx())] = stamp;
      for (size_t qi = 0; qi < queue.size(); ++qi) {
        for (auto w : tm_.vv_range(queue[qi])) {
          if (mark[static_cast<size_t>(w.idx())] == stamp) continue;
          if ((to_eigen(tm_.point(w)) - pr).norm() < min_len_) {
            mark[static_cast<size_t>(w.idx())] = stamp;
            queue.push_back(w);
          }
        }
      }
      if (queue.size() == 1) continue;  // a lone vertex is a disk
      long E2 = 0, F3 = 0;
      for (auto v : queue) {
        for (auto w : tm_.vv_range(v))
          if (mark[static_cast<size_t>(w.idx())] == stamp) ++E2;
        for (auto f : tm_.vf_range(v)) {
          bool in = true;
          for (auto u : tm_.fv_range(f)) in = in && mark[static_cast<size_t>(u.idx())] == stamp;
          if (in) ++F3;
        }
      }
      const long chi = static_cast<long>(queue.size()) - E2 / 2 + F3 / 3;
      if (chi != 1) {
        newly[static_cast<size_t>(root.idx())] = 1;
        ++count;
      }
    }
    for (auto v : tm_.vertices())
      if (newly[static_cast<size_t>(v.idx())]) tm_.property(fixed_, v) = 1;
    return count;
  }

  McfOptions opt_;
  TriMesh tm_;
  OpenMesh::VPropHandleT<int> rep_;
  OpenMesh::VPropHandleT<char> fixed_;
  std::vector<Vec3> pole_;  // per union-find id (the rep of a live vertex is a root)
  std::vector<char> has_pole_;
  UnionFind uf_;
  double diag_ = 1, min_len_ = 0, area0_ = 1;
  int removed_ = 0;
  double t_solve_ = 0, t_remesh_ = 0, t_degen_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Meso-skeleton -> curve: collapse the edges that still carry triangles, shortest first (ties by
// vertex ids), until no triangle is left. Positions stay put; a node ends at the mean of the
// meso-skeleton vertices merged into it.
struct CurveResult {
  std::vector<Vec3> positions;
  std::vector<std::array<int, 2>> edges;
  std::vector<int> meso_to_node;
};

CurveResult meso_to_curve(const std::vector<Vec3>& P, const std::vector<std::array<int, 3>>& F) {
  const int n = static_cast<int>(P.size());
  std::vector<std::array<int, 3>> faces = F;
  std::vector<char> face_alive(F.size(), 1);
  std::vector<std::vector<int>> vf(static_cast<size_t>(n));
  std::vector<std::vector<int>> nb(static_cast<size_t>(n));
  for (size_t f = 0; f < F.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F[f][static_cast<size_t>(k)], b = F[f][static_cast<size_t>((k + 1) % 3)];
      vf[static_cast<size_t>(a)].push_back(static_cast<int>(f));
      nb[static_cast<size_t>(a)].push_back(b);
      nb[static_cast<size_t>(b)].push_back(a);
    }
  for (auto& v : nb) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  }
  std::vector<int> parent(static_cast<size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<char> alive(static_cast<size_t>(n), 1);
  auto has_face = [&](int a, int b) {
    auto& fl = vf[static_cast<size_t>(a)];
    fl.erase(std::remove_if(fl.begin(), fl.end(),
                            [&](int f) { return !face_alive[static_cast<size_t>(f)]; }),
             fl.end());
    for (int f : fl) {
      const auto& t = faces[static_cast<size_t>(f)];
      if (t[0] == b || t[1] == b || t[2] == b) return true;
    }
    return false;
  };
  using Item = std::tuple<double, int, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
  auto push = [&](int a, int b) {
    if (a > b) std::swap(a, b);
    pq.push({(P[static_cast<size_t>(a)] - P[static_cast<size_t>(b)]).squaredNorm(), a, b});
  };
  for (int a = 0; a < n; ++a)
    for (int b : nb[static_cast<size_t>(a)])
      if (a < b) push(a, b);
  while (!pq.empty()) {
    const auto [l2, a, b] = pq.top();
    pq.pop();
    (void)l2;
    if (!alive[static_cast<size_t>(a)] || !alive[static_cast<size_t>(b)]) continue;
    const auto& na = nb[static_cast<size_t>(a)];
    if (!std::binary_search(na.begin(), na.end(), b)) continue;
    if (!has_face(a, b)) continue;
    // Collapse b into a (a < b).
    const int keep = a, gone = b;
    for (int f : vf[static_cast<size_t>(gone)]) {
      if (!face_alive[static_cast<size_t>(f)]) continue;
      auto& t = faces[static_cast<size_t>(f)];
      if (t[0] == keep || t[1] == keep || t[2] == keep) {
        face_alive[static_cast<size_t>(f)] = 0;
        continue;
      }
      for (auto& x : t)
        if (x == gone) x = keep;
      vf[static_cast<size_t>(keep)].push_back(f);
    }
    vf[static_cast<size_t>(gone)].clear();
    auto& nk = nb[static_cast<size_t>(keep)];
    for (int x : nb[static_cast<size_t>(gone)]) {
      auto& nx = nb[static_cast<size_t>(x)];
      nx.erase(std::lower_bound(nx.begin(), nx.end(), gone));
      if (x == keep) continue;
      auto it = std::lower_bound(nx.begin(), nx.end(), keep);
      if (it == nx.end() || *it != keep) nx.insert(it, keep);
      auto jt = std::lower_bound(nk.begin(), nk.end(), x);
      if (jt == nk.end() || *jt != x) nk.insert(jt, x);
    }
    nb[static_cast<size_t>(gone)].clear();
    alive[static_cast<size_t>(gone)] = 0;
    parent[static_cast<size_t>(gone)] = keep;
    for (int x : nk) push(keep, x);
  }
  CurveResult r;
  std::vector<int> node_of(static_cast<size_t>(n), -1);
  for (int v = 0; v < n; ++v)
    if (alive[static_cast<size_t>(v)]) {
      node_of[static_cast<size_t>(v)] = static_cast<int>(r.positions.size());
      r.positions.push_back(Vec3::Zero());
    }
  std::vector<int> count(r.positions.size(), 0);
  r.meso_to_node.resize(static_cast<size_t>(n));
  for (int v = 0; v < n; ++v) {
    int root = v;
    while (parent[static_cast<size_t>(root)] != root) root = parent[static_cast<size_t>(root)];
    const int node = node_of[static_cast<size_t>(root)];
    r.meso_to_node[static_cast<size_t>(v)] = node;
    r.positions[static_cast<size_t>(node)] += P[static_cast<size_t>(v)];
    ++count[static_cast<size_t>(node)];
  }
  for (size_t i = 0; i < r.positions.size(); ++i) r.positions[i] /= count[i];
  for (int a = 0; a < n; ++a)
    if (alive[static_cast<size_t>(a)])
      for (int b : nb[static_cast<size_t>(a)])
        if (a < b)
          r.edges.push_back({node_of[static_cast<size_t>(a)], node_of[static_cast<size_t>(b)]});
  return r;
}

}  // namespace

Eigen::MatrixXd shrinking_ball_medial_points(const Mesh& mesh, std::vector<char>* valid_out,
                                             const std::vector<char>* query) {
  const int nv = mesh.num_vertices();
  if (!mesh.V.allFinite())
    throw AlgorithmError("shrinking_ball_medial_points: vertex positions are not finite");
  std::vector<Vec3> pts(static_cast<size_t>(nv));
  for (int i = 0; i < nv; ++i) pts[static_cast<size_t>(i)] = mesh.V.row(i).transpose();
  const std::vector<Vec3> normals = vertex_normals(mesh);
  const KdTree tree(pts);
  const double diag = bbox_diagonal(mesh);
  const TriangleBvh bvh(mesh.V, mesh.F);
  Eigen::MatrixXd out(nv, 3);
  std::vector<char> valid(static_cast<size_t>(nv), 0);
  for (int i = 0; i < nv; ++i) {
    const Vec3& p = pts[static_cast<size_t>(i)];
    const Vec3 n_in = -normals[static_cast<size_t>(i)];
    out.row(i) = p.transpose();
    if (n_in.squaredNorm() == 0 || nv < 4) continue;
    if (query && !(*query)[static_cast<size_t>(i)]) continue;
    // Upper bound: the ball cannot reach past the surface point hit by the inward normal ray,
    // which must leave the solid there (else the normal does not point inside).
    int hit_face = -1;
    const double hit = bvh.first_hit(p, n_in, 1e-9 * diag, &hit_face);
    if (hit_face < 0 || !std::isfinite(hit)) continue;
    {
      const Vec3 a = mesh.V.row(mesh.F(hit_face, 0)), b = mesh.V.row(mesh.F(hit_face, 1)),
                 cc = mesh.V.row(mesh.F(hit_face, 2));
      if ((b - a).cross(cc - a).dot(n_in) <= 0) continue;
    }
    double r = 0.5 * hit;
    Vec3 c = p + r * n_in;
    bool converged = false;
    for (int it = 0; it < 60; ++it) {
      const double rr = r * (1 - 1e-9);
      const int q = tree.any_within(c, rr * rr, i);
      if (q < 0) {
        converged = true;
        break;
      }
      const Vec3 qp = pts[static_cast<size_t>(q)] - p;
      const double denom = 2.0 * n_in.dot(qp);
      if (!(denom > 0)) break;
      const double r_new = qp.squaredNorm() / denom;
      if (!(r_new < r) || !(r_new > 0)) {
        converged = true;
        break;
      }
      r = r_new;
      c = p + r * n_in;
    }
    // c lies on the inward segment before the first exit, hence inside.
    if (converged && c.allFinite() && r > 0) {
      out.row(i) = c.transpose();
      valid[static_cast<size_t>(i)] = 1;
    }
  }
  if (valid_out) *valid_out = std::move(valid);
  return out;
}

RawSkeleton compute_mcf_skeleton(const Mesh& mesh, const McfOptions& options, McfStats* stats) {
  if (mesh.num_vertices() < 4 || mesh.num_faces() < 4)
    throw AlgorithmError("compute_mcf_skeleton: mesh too small (" +
                         std::to_string(mesh.num_vertices()) + " vertices)");
  if (!mesh.V.allFinite())
    throw AlgorithmError("compute_mcf_skeleton: vertex positions are not finite");
  if (!(options.omega_H > 0) || options.omega_M < 0 || !(options.min_edge_length > 0) ||
      options.max_iterations < 1)
    throw AlgorithmError(
        "compute_mcf_skeleton: invalid options (omega_H > 0, omega_M >= 0, "
        "min_edge_length > 0, max_iterations >= 1 required)");
  CpuClock sw;
  Contraction contraction(mesh, options);
  McfStats local;
  const std::vector<char> alive = contraction.precollapse(mesh.num_vertices());
  if (options.omega_M > 0) {
    std::vector<char> valid;
    const Eigen::MatrixXd poles = shrinking_ball_medial_points(mesh, &valid, &alive);
    contraction.set_poles(poles, valid);
    local.poles_used = static_cast<int>(std::count(valid.begin(), valid.end(), 1));
    log_verbose("mcf: input collapse and medial points: " + std::to_string(sw.seconds()) +
                " s CPU");
  }
  contraction.run(&local);
  std::vector<Vec3> P;
  std::vector<std::array<int, 3>> F;
  std::vector<int> input_to_meso;
  contraction.export_meso(mesh.num_vertices(), P, F, input_to_meso);
  CurveResult curve = meso_to_curve(P, F);
  RawSkeleton raw;
  raw.node_positions = curve.positions;
  raw.edges = curve.edges;
  raw.vertex_node.resize(static_cast<size_t>(mesh.num_vertices()));
  raw.vertex_contracted.resize(static_cast<size_t>(mesh.num_vertices()));
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    const int m = input_to_meso[static_cast<size_t>(i)];
    raw.vertex_node[static_cast<size_t>(i)] = curve.meso_to_node[static_cast<size_t>(m)];
    raw.vertex_contracted[static_cast<size_t>(i)] = P[static_cast<size_t>(m)];
  }
  for (const auto& p : raw.node_positions)
    if (!p.allFinite()) throw AlgorithmError("compute_mcf_skeleton: non-finite node position");
  if (stats) *stats = local;
  return raw;
}

}  // namespace xparam
