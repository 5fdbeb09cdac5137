#include "common/synthetic_shapes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <random>
#include <string>
#include <unordered_map>

#include "common/errors.h"

namespace xparam {
namespace {

using Vec3 = Eigen::Vector3d;

double clamp01(double x) { return std::min(1.0, std::max(0.0, x)); }
double smoothstep(double x) {
  x = clamp01(x);
  return x * x * (3 - 2 * x);
}

double segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? clamp01((p - a).dot(ab) / l2) : 0.0;
  return (p - a - t * ab).norm();
}

double bone_distance(const Vec3& p, const SyntheticBone& b) {
  return segment_distance(p, b.a, b.b) - b.radius;
}

// With the gradient (unit vector away from the segment).
double bone_distance(const Vec3& p, const SyntheticBone& b, Vec3* gradient) {
  const Vec3 ab = b.b - b.a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? clamp01((p - b.a).dot(ab) / l2) : 0.0;
  const Vec3 r = p - b.a - t * ab;
  const double n = r.norm();
  *gradient = n > 0 ? Vec3(r / n) : Vec3::UnitY();
  return n - b.radius;
}

// Polynomial smooth minimum of radius k (k = 0: plain minimum).
double smooth_min(double a, double b, double k) {
  if (k <= 0) return std::min(a, b);
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

Eigen::Matrix3d rotation_z(double angle) {
  return Eigen::AngleAxisd(angle, Vec3::UnitZ()).toRotationMatrix();
}

// The implicit model: negative inside, smooth union of the bones' capsule distances. The
// smooth minimum keeps the function 1-Lipschitz; it is within blend/4 of the plain minimum.
class ImplicitModel {
 public:
  ImplicitModel(const std::vector<SyntheticBone>& bones, double blend, double scale)
      : bones_(bones), blend_(blend), tol_(1e-10 * scale) {}

  double value(const Vec3& p) const {
    double d = bone_distance(p, bones_[0]);
    for (size_t i = 1; i < bones_.size(); ++i)
      d = smooth_min(d, bone_distance(p, bones_[i]), blend_);
    return d;
  }
  /// Value and (analytic) gradient.
  double value(const Vec3& p, Vec3* gradient) const {
    Vec3 g;
    double d = bone_distance(p, bones_[0], &g);
    for (size_t i = 1; i < bones_.size(); ++i) {
      Vec3 gi;
      const double di = bone_distance(p, bones_[i], &gi);
      // smooth_min(d, di): the smaller argument gets weight 1 - h/2, the larger h/2.
      const double h = blend_ > 0 ? std::max(blend_ - std::abs(d - di), 0.0) / blend_ : 0.0;
      const double w = d < di ? 1 - 0.5 * h : 0.5 * h;  // weight of d
      g = w * g + (1 - w) * gi;
      d = smooth_min(d, di, blend_);
    }
    *gradient = g;
    return d;
  }
  Vec3 gradient(const Vec3& p) const {
    Vec3 g;
    value(p, &g);
    return g;
  }
  Vec3 normal(const Vec3& p) const {
    Vec3 g = gradient(p);
    const double n = g.norm();
    return n > 0 ? Vec3(g / n) : Vec3::UnitX();
  }
  double blend() const { return blend_; }
  /// Newton steps along the gradient onto the zero set.
  Vec3 project(Vec3 p) const {
    for (int it = 0; it < 8; ++it) {
      Vec3 g;
      const double f = value(p, &g);
      if (std::abs(f) < tol_) break;
      const double g2 = g.squaredNorm();
      if (g2 < 1e-12) break;
      p -= f * g / g2;
    }
    return p;
  }

 private:
  std::vector<SyntheticBone> bones_;
  double blend_, tol_;
};

// ---------------------------------------------------------------------------------------------
// Marching tetrahedra on a regular grid with the Freudenthal (Kuhn) split of every cube into 6
// tetrahedra around the main diagonal; neighbouring cubes agree on their shared faces, so the
// piecewise-linear zero set is a closed 2-manifold (grid values are never exactly 0).

Mesh marching_tetrahedra(const ImplicitModel& model, const Vec3& lo, double h, int nx, int ny,
                         int nz) {
  const auto gid = [&](int i, int j, int k) {
    return static_cast<int64_t>(i) + static_cast<int64_t>(nx) * (j + static_cast<int64_t>(ny) * k);
  };
  // Values on the grid; blocks far from the surface only get their (correctly signed) centre
  // value: the function is 1-Lipschitz, so no grid edge with an endpoint there crosses the
  // surface, and the crossing edges see exact values at both ends.
  std::vector<double> val(static_cast<size_t>(nx) * ny * nz);
  const int B = 8;
  for (int bk = 0; bk < nz; bk += B)
    for (int bj = 0; bj < ny; bj += B)
      for (int bi = 0; bi < nx; bi += B) {
        const int ei = std::min(bi + B, nx), ej = std::min(bj + B, ny), ek = std::min(bk + B, nz);
        const Vec3 c = lo + h * 0.5 * Vec3(bi + ei - 1, bj + ej - 1, bk + ek - 1);
        const double half_diag = 0.5 * h * Vec3(ei - bi - 1, ej - bj - 1, ek - bk - 1).norm();
        const double fc = model.value(c);
        const bool far = std::abs(fc) > half_diag + 2 * h + 0.25 * model.blend();
        for (int k = bk; k < ek; ++k)
          for (int j = bj; j < ej; ++j)
            for (int i = bi; i < ei; ++i) {
              double v = far ? fc : model.value(lo + h * Vec3(i, j, k));
              if (v == 0.0) v = 1e-12 * h;  // never exactly on the surface
              val[static_cast<size_t>(gid(i, j, k))] = v;
            }
      }

  // The 6 tetrahedra: paths 0 -> e_p0 -> e_p0 + e_p1 -> 7 over the axis permutations.
  static const int kPerm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  int tets[6][4];
  for (int t = 0; t < 6; ++t) {
    tets[t][0] = 0;
    tets[t][1] = 1 << kPerm[t][0];
    tets[t][2] = tets[t][1] | (1 << kPerm[t][1]);
    tets[t][3] = 7;
  }
  const auto corner = [](int c) { return Eigen::Vector3i(c & 1, (c >> 1) & 1, (c >> 2) & 1); };

  std::vector<Vec3> points;
  std::vector<std::array<int, 3>> tris;
  std::unordered_map<uint64_t, int> edge_vertex;  // lookup only; indices follow creation order
  const uint64_t ncells = static_cast<uint64_t>(nx) * ny * nz;

  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        int64_t g[8];
        double f[8];
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          g[c] = gid(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          f[c] = val[static_cast<size_t>(g[c])];
          (f[c] < 0 ? any_in : any_out) = true;
        }
        if (!any_in || !any_out) continue;
        const auto vertex_on = [&](int ca, int cb) {
          int64_t ga = g[ca], gb = g[cb];
          double fa = f[ca], fb = f[cb];
          if (ga > gb) {
            std::swap(ga, gb);
            std::swap(fa, fb);
          }
          const uint64_t key = static_cast<uint64_t>(ga) * ncells + static_cast<uint64_t>(gb);
          auto it = edge_vertex.find(key);
          if (it != edge_vertex.end()) return it->second;
          const auto pos = [&](int64_t id) {
            const int64_t ii = id % nx, jj = (id / nx) % ny,
                          kk = id / (static_cast<int64_t>(nx) * ny);
            return Vec3(lo + h * Vec3(static_cast<double>(ii), static_cast<double>(jj),
                                      static_cast<double>(kk)));
          };
          const double t = std::min(0.99, std::max(0.01, fa / (fa - fb)));
          const int id = static_cast<int>(points.size());
          points.push_back(pos(ga) + t * (pos(gb) - pos(ga)));
          edge_vertex.emplace(key, id);
          return id;
        };
        const auto orient = [&](int a, int b, int c, int d) {
          const Eigen::Vector3i pa = corner(a);
          const Eigen::Matrix3i m =
              (Eigen::Matrix3i() << corner(b) - pa, corner(c) - pa, corner(d) - pa).finished();
          return m.determinant();
        };
        for (const auto& tet : tets) {
          int in[4], out[4], ni = 0, no = 0;
          for (int c : tet) (f[c] < 0 ? in[ni++] : out[no++]) = c;
          if (ni == 0 || no == 0) continue;
          if (ni == 1 || ni == 3) {
            // a: the lone vertex; b, c, d the others with (a, b, c, d) positively oriented.
            int a = ni == 1 ? in[0] : out[0];
            int b = ni == 1 ? out[0] : in[0], c = ni == 1 ? out[1] : in[1],
                d = ni == 1 ? out[2] : in[2];
            if (orient(a, b, c, d) < 0) std::swap(c, d);
            const int ab = vertex_on(a, b), ac = vertex_on(a, c), ad = vertex_on(a, d);
            // Normal away from a when a is inside, towards a when a is outside.
            if (ni == 1)
              tris.push_back({ab, ac, ad});
            else
              tris.push_back({ab, ad, ac});
          } else {
            int a = in[0], b = in[1], c = out[0], d = out[1];
            if (orient(a, b, c, d) < 0) std::swap(c, d);
            // Quad (ac, ad, bd, bc) faces outward; split along its shorter diagonal.
            const int ac = vertex_on(a, c), ad = vertex_on(a, d), bd = vertex_on(b, d),
                      bc = vertex_on(b, c);
            const double d1 =
                (points[static_cast<size_t>(ac)] - points[static_cast<size_t>(bd)]).squaredNorm();
            const double d2 =
                (points[static_cast<size_t>(ad)] - points[static_cast<size_t>(bc)]).squaredNorm();
            if (d1 <= d2) {
              tris.push_back({ac, ad, bd});
              tris.push_back({ac, bd, bc});
            } else {
              tris.push_back({ad, bd, bc});
              tris.push_back({ad, bc, ac});
            }
          }
        }
      }
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t i = 0; i < points.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = points[i];
  m.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f)
    m.F.row(static_cast<Eigen::Index>(f)) << tris[f][0], tris[f][1], tris[f][2];
  return m;
}

// ---------------------------------------------------------------------------------------------
// Isotropic remeshing (Botsch & Kobbelt 2004) against the implicit surface. Every operation keeps
// the topology (link condition for collapses, no duplicate edges for flips) and refuses to make
// a triangle whose normal disagrees with the implicit surface's normal.

class Remesher {
 public:
  Remesher(TriMesh& mesh, const ImplicitModel& model, double edge_length)
      : m_(mesh), model_(model), lo_(0.8 * edge_length), hi_(4.0 / 3.0 * edge_length) {
    m_.request_vertex_status();
    m_.request_edge_status();
    m_.request_face_status();
  }

  void run(int iterations) {
    for (int it = 0; it < iterations; ++it) {
      split_long_edges();
      collapse_short_edges();
      flip_edges(false);
      smooth(0.6);
    }
    // Finish with Delaunay flips (better angles) and light smoothing.
    for (int it = 0; it < 3; ++it) {
      flip_edges(true);
      smooth(0.4);
    }
    flip_edges(true);
  }

 private:
  Vec3 P(TriMesh::VertexHandle v) const {
    const auto& p = m_.point(v);
    return Vec3(p[0], p[1], p[2]);
  }
  void set(TriMesh::VertexHandle v, const Vec3& p) {
    m_.set_point(v, TriMesh::Point(p[0], p[1], p[2]));
  }

  // True if triangle (p0, p1, p2) is non-degenerate and faces the way the surface does
  // (its normal within acos(min_cos) of `normal`, by default the surface normal at its centroid).
  bool face_ok(const Vec3& p0, const Vec3& p1, const Vec3& p2, double min_cos,
               const Vec3* normal = nullptr) const {
    const Vec3 n = (p1 - p0).cross(p2 - p0);
    const double len = n.norm();
    if (!(len > 1e-14 * lo_ * lo_)) return false;
    const Vec3 ref = normal ? *normal : model_.normal((p0 + p1 + p2) / 3.0);
    return n.dot(ref) > min_cos * len;
  }

  void split_long_edges() {
    for (int pass = 0; pass < 8; ++pass) {
      bool any = false;
      for (size_t i = 0; i < m_.n_edges(); ++i) {
        const TriMesh::EdgeHandle e(static_cast<int>(i));
        if (m_.status(e).deleted()) continue;
        const auto h = m_.halfedge_handle(e, 0);
        const Vec3 a = P(m_.from_vertex_handle(h)), b = P(m_.to_vertex_handle(h));
        if ((a - b).norm() <= hi_) continue;
        const Vec3 mid = model_.project(0.5 * (a + b));
        m_.split(e, TriMesh::Point(mid[0], mid[1], mid[2]));
        any = true;
      }
      if (!any) break;
    }
  }

  bool collapse_ok(TriMesh::HalfedgeHandle h) {
    const auto v0 = m_.from_vertex_handle(h), v1 = m_.to_vertex_handle(h);
    if (m_.valence(v0) + m_.valence(v1) > 16) return false;
    const Vec3 p1 = P(v1);
    for (auto w : m_.vv_range(v0))
      if (w != v1 && (P(w) - p1).norm() > hi_) return false;
    const auto vl = m_.to_vertex_handle(m_.next_halfedge_handle(h));
    const auto vr = m_.to_vertex_handle(m_.next_halfedge_handle(m_.opposite_halfedge_handle(h)));
    if (m_.valence(vl) <= 3 || m_.valence(vr) <= 3) return false;
    if (!m_.is_collapse_ok(h)) return false;
    // The faces around v0 are within 2 hi_ of v1: compare them with the normal there.
    const Vec3 normal = model_.normal(p1);
    for (auto f : m_.vf_range(v0)) {
      Vec3 q[3];
      int k = 0;
      bool has_v1 = false;
      for (auto v : m_.fv_range(f)) {
        if (v == v1) has_v1 = true;
        q[k++] = v == v0 ? p1 : P(v);
      }
      if (has_v1) continue;  // removed by the collapse
      if (!face_ok(q[0], q[1], q[2], 0.3, &normal)) return false;
    }
    return true;
  }

  void collapse_short_edges() {
    for (int pass = 0; pass < 8; ++pass) {
      bool any = false;
      for (size_t i = 0; i < m_.n_edges(); ++i) {
        const TriMesh::EdgeHandle e(static_cast<int>(i));
        if (m_.status(e).deleted()) continue;
        const auto h0 = m_.halfedge_handle(e, 0);
        if ((P(m_.from_vertex_handle(h0)) - P(m_.to_vertex_handle(h0))).norm() >= lo_) continue;
        for (auto h : {h0, m_.opposite_halfedge_handle(h0)}) {
          if (!collapse_ok(h)) continue;
          m_.collapse(h);
          any = true;
          break;
        }
      }
      if (!any) break;
    }
    m_.garbage_collection();
  }

  static double angle_at(const Vec3& apex, const Vec3& p, const Vec3& q) {
    const Vec3 u = p - apex, v = q - apex;
    return std::atan2(u.cross(v).norm(), u.dot(v));
  }

  void flip_edges(bool delaunay) {
    for (int pass = 0; pass < (delaunay ? 8 : 1); ++pass) {
      bool any = false;
      for (size_t i = 0; i < m_.n_edges(); ++i) {
        const TriMesh::EdgeHandle e(static_cast<int>(i));
        if (m_.status(e).deleted() || !m_.is_flip_ok(e)) continue;
        const auto h = m_.halfedge_handle(e, 0), o = m_.opposite_halfedge_handle(h);
        const auto va = m_.from_vertex_handle(h), vb = m_.to_vertex_handle(h);
        const auto vc = m_.to_vertex_handle(m_.next_halfedge_handle(h));
        const auto vd = m_.to_vertex_handle(m_.next_halfedge_handle(o));
        const int a = static_cast<int>(m_.valence(va)), b = static_cast<int>(m_.valence(vb));
        const int c = static_cast<int>(m_.valence(vc)), d = static_cast<int>(m_.valence(vd));
        if (a <= 3 || b <= 3) continue;
        const Vec3 pa = P(va), pb = P(vb), pc = P(vc), pd = P(vd);
        if (delaunay) {
          if (angle_at(pc, pa, pb) + angle_at(pd, pa, pb) <= M_PI + 1e-9) continue;
        } else {
          const auto dev = [](int x) { return std::abs(x - 6); };
          const int before = dev(a) + dev(b) + dev(c) + dev(d);
          const int after = dev(a - 1) + dev(b - 1) + dev(c + 1) + dev(d + 1);
          if (after >= before) continue;
        }
        // Faces (a, b, c) and (b, a, d) become (a, d, c) and (d, b, c).
        if (!face_ok(pa, pd, pc, 0.5) || !face_ok(pd, pb, pc, 0.5)) continue;
        m_.flip(e);
        any = true;
      }
      if (!any) break;
    }
  }

  void smooth(double lambda) {
    std::vector<Vec3> next(m_.n_vertices());
    for (auto v : m_.vertices()) {
      const Vec3 p = P(v);
      Vec3 q = Vec3::Zero();
      int n = 0;
      for (auto w : m_.vv_range(v)) {
        q += P(w);
        ++n;
      }
      next[static_cast<size_t>(v.idx())] = p;
      if (n == 0) continue;
      const Vec3 nrm = model_.normal(p);
      Vec3 delta = q / n - p;
      delta -= nrm * nrm.dot(delta);
      next[static_cast<size_t>(v.idx())] = model_.project(p + lambda * delta);
    }
    // Accept each move only if it keeps the incident triangles facing outward.
    for (auto v : m_.vertices()) {
      const Vec3 old = P(v);
      const Vec3& p = next[static_cast<size_t>(v.idx())];
      set(v, p);
      const Vec3 normal = model_.normal(p);
      bool ok = true;
      for (auto f : m_.vf_range(v)) {
        Vec3 q[3];
        int k = 0;
        for (auto w : m_.fv_range(f)) q[k++] = P(w);
        if (!face_ok(q[0], q[1], q[2], 0.0, &normal)) {
          ok = false;
          break;
        }
      }
      if (!ok) set(v, old);
    }
  }

  TriMesh& m_;
  const ImplicitModel& model_;
  double lo_, hi_;
};

// ---------------------------------------------------------------------------------------------
// Shapes from bones + limbs.

struct LimbSpec {
  std::string name;
  Vec3 joint;
  Vec3 axis;      // unit direction of the limb's first bone
  double t0, t1;  // weight ramps 0 -> 1 for (p - joint) . axis in [t0, t1]
  double s0, s1;  // full weight within s0 of the limb's tubes, none beyond s1
  double radius;  // of the first bone: width of the competition with other limbs
};

// Distance from the joint along `axis` at which the body bones' union is left (0 if no body).
double exit_distance(const std::vector<SyntheticBone>& bones, const Vec3& joint, const Vec3& axis) {
  const auto body = [&](double t) {
    double d = std::numeric_limits<double>::infinity();
    for (const auto& b : bones)
      if (b.limb < 0) d = std::min(d, bone_distance(joint + t * axis, b));
    return d;
  };
  if (!(body(0) < 0)) return 0;
  double lo = 0, hi = 1e-3;
  while (body(hi) < 0) {
    lo = hi;
    hi *= 2;
  }
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (body(mid) < 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

LimbSpec limb_spec(const std::vector<SyntheticBone>& bones, int limb, const std::string& name,
                   const Vec3& joint, double blend) {
  const SyntheticBone* first = nullptr;
  for (const auto& b : bones)
    if (b.limb == limb) {
      first = &b;
      break;
    }
  LimbSpec s;
  s.name = name;
  s.joint = joint;
  s.axis = (first->b - first->a).normalized();
  const double e = exit_distance(bones, joint, s.axis);
  const double r = first->radius;
  // The ramp is centred where the limb leaves the body; it is wider for joints deep inside
  // the body (larger displacements at the surface when posed).
  const double half_width = std::max(r, 0.5 * e);
  s.t0 = e - half_width;
  s.t1 = e + half_width;
  s.s0 = blend + 0.25 * r;
  s.s1 = s.s0 + 1.5 * r;
  s.radius = r;
  return s;
}

void check_topology(const Mesh& m, const std::string& who) {
  const int nv = m.num_vertices();
  std::unordered_map<uint64_t, int> edges;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      if (a > b) std::swap(a, b);
      ++edges[static_cast<uint64_t>(a) * static_cast<uint64_t>(nv) + static_cast<uint64_t>(b)];
    }
  for (const auto& kv : edges)
    if (kv.second != 2)
      throw AlgorithmError(who + ": generated mesh has an edge shared by " +
                           std::to_string(kv.second) + " faces");
  const long chi = static_cast<long>(nv) - static_cast<long>(edges.size()) + m.num_faces();
  if (chi != 2)
    throw AlgorithmError(who + ": generated mesh has Euler characteristic " + std::to_string(chi) +
                         " (expected 2: one genus-0 component); use a smaller edge_length");
  std::vector<std::vector<int>> adj(static_cast<size_t>(nv));
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) adj[static_cast<size_t>(m.F(f, k))].push_back(m.F(f, (k + 1) % 3));
  std::vector<char> seen(static_cast<size_t>(nv), 0);
  std::queue<int> q;
  q.push(0);
  seen[0] = 1;
  int count = 0;
  while (!q.empty()) {
    const int v = q.front();
    q.pop();
    ++count;
    for (int w : adj[static_cast<size_t>(v)])
      if (!seen[static_cast<size_t>(w)]) {
        seen[static_cast<size_t>(w)] = 1;
        q.push(w);
      }
  }
  if (count != nv) throw AlgorithmError(who + ": generated mesh has several components");
  if (signed_volume(m) <= 0) throw AlgorithmError(who + ": generated mesh is inward oriented");
}

SyntheticShape build_shape(const std::string& who, const std::vector<SyntheticBone>& bones,
                           const std::vector<LimbSpec>& limbs, const SyntheticMeshOptions& opt) {
  double min_radius = std::numeric_limits<double>::infinity();
  for (const auto& b : bones) min_radius = std::min(min_radius, b.radius);
  if (!(opt.edge_length > 0)) throw InvalidInputError(who, "edge_length must be positive");
  if (opt.edge_length > 2 * min_radius)
    throw InvalidInputError(who, "edge_length " + std::to_string(opt.edge_length) +
                                     " is too coarse for the thinnest bone (radius " +
                                     std::to_string(min_radius) + "; at most twice the radius)");
  if (!(opt.blend >= 0)) throw InvalidInputError(who, "blend must be >= 0");
  if (opt.remesh_iterations < 0) throw InvalidInputError(who, "remesh_iterations must be >= 0");

  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const auto& b : bones) {
    lo = lo.cwiseMin(b.a.cwiseMin(b.b) - Vec3::Constant(b.radius));
    hi = hi.cwiseMax(b.a.cwiseMax(b.b) + Vec3::Constant(b.radius));
  }
  const double scale = (hi - lo).norm();
  const ImplicitModel model(bones, opt.blend, scale);
  const double h = std::min(0.8 * opt.edge_length, min_radius / 2.0);
  lo -= Vec3::Constant(2.5 * h);
  hi += Vec3::Constant(2.5 * h);
  const Eigen::Vector3i n = (((hi - lo) / h).array().ceil().cast<int>() + 1).matrix();
  Mesh raw = marching_tetrahedra(model, lo, h, n[0], n[1], n[2]);

  TriMesh tm = to_openmesh(raw);
  Remesher(tm, model, opt.edge_length).run(opt.remesh_iterations);
  tm.garbage_collection();

  SyntheticShape s;
  s.mesh = from_openmesh(tm);
  s.bones = bones;
  s.edge_length = opt.edge_length;
  check_topology(s.mesh, who);

  const int nv = s.mesh.num_vertices();
  const int nl = static_cast<int>(limbs.size());
  s.limb_weights = Eigen::MatrixXd::Zero(nv, nl);
  // Weight of limb l: a ramp along the limb's axis across the joint, times a falloff with the
  // distance from the limb's tubes, times a competition term that hands vertices nearer to
  // another limb's tubes over to that limb (so neighbouring legs do not drag each other).
  std::vector<double> sd(static_cast<size_t>(nl));
  for (int i = 0; i < nv; ++i) {
    const Vec3 p = s.mesh.V.row(i).transpose();
    for (int l = 0; l < nl; ++l) {
      double d = std::numeric_limits<double>::infinity();
      for (const auto& b : bones)
        if (b.limb == l) d = std::min(d, bone_distance(p, b));
      sd[static_cast<size_t>(l)] = d;
    }
    double sum = 0;
    for (int l = 0; l < nl; ++l) {
      const LimbSpec& L = limbs[static_cast<size_t>(l)];
      const double d = sd[static_cast<size_t>(l)];
      double other = std::numeric_limits<double>::infinity();
      for (int m = 0; m < nl; ++m)
        if (m != l) other = std::min(other, sd[static_cast<size_t>(m)]);
      const double t = (p - L.joint).dot(L.axis);
      double w =
          smoothstep((t - L.t0) / (L.t1 - L.t0)) * (1 - smoothstep((d - L.s0) / (L.s1 - L.s0)));
      if (std::isfinite(other)) w *= smoothstep(0.5 + (other - d) / (2 * L.radius));
      s.limb_weights(i, l) = w;
      sum += w;
    }
    if (sum > 1) s.limb_weights.row(i) /= sum;
  }
  // Diffuse the weights over the surface (about `width` in model units) so that they have no
  // sharp corners where a limb meets the body: linear blend skinning then stays fold-free.
  {
    double width = 0;
    for (const auto& L : limbs) width = std::max(width, L.radius);
    const double ratio = width / opt.edge_length;
    const int iterations = static_cast<int>(std::ceil(2 * ratio * ratio));
    std::vector<std::vector<int>> adj(static_cast<size_t>(nv));
    for (int f = 0; f < s.mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        adj[static_cast<size_t>(s.mesh.F(f, k))].push_back(s.mesh.F(f, (k + 1) % 3));
    Eigen::MatrixXd next(nv, nl);
    for (int it = 0; it < iterations; ++it) {
      for (int i = 0; i < nv; ++i) {
        Eigen::RowVectorXd acc = Eigen::RowVectorXd::Zero(nl);
        for (int w : adj[static_cast<size_t>(i)]) acc += s.limb_weights.row(w);
        next.row(i) = 0.5 * s.limb_weights.row(i) +
                      (0.5 / static_cast<double>(adj[static_cast<size_t>(i)].size())) * acc;
      }
      s.limb_weights.swap(next);
    }
  }
  s.vertex_limb.assign(static_cast<size_t>(nv), -1);
  for (int i = 0; i < nv; ++i) {
    int best = -1;
    double bw = 0.5;
    for (int l = 0; l < nl; ++l)
      if (s.limb_weights(i, l) >= bw &&
          (best < 0 || s.limb_weights(i, l) > s.limb_weights(i, best))) {
        best = l;
        bw = s.limb_weights(i, l);
      }
    s.vertex_limb[static_cast<size_t>(i)] = best;
  }
  for (int l = 0; l < nl; ++l) {
    const SyntheticBone* last = nullptr;
    for (const auto& b : bones)
      if (b.limb == l) last = &b;
    const Vec3 dir = (last->b - last->a).normalized();
    int best = -1;
    double bd = -std::numeric_limits<double>::infinity();
    for (int i = 0; i < nv; ++i) {
      if (s.vertex_limb[static_cast<size_t>(i)] != l) continue;
      const double d = (s.mesh.V.row(i).transpose() - last->b).dot(dir);
      if (d > bd) {
        bd = d;
        best = i;
      }
    }
    if (best < 0)
      throw AlgorithmError(who + ": limb '" + limbs[static_cast<size_t>(l)].name +
                           "' has no vertices");
    s.tips.push_back(last->b);
    s.tip_names.push_back(limbs[static_cast<size_t>(l)].name);
    s.tip_vertex.push_back(best);
    s.joints.push_back(limbs[static_cast<size_t>(l)].joint);
  }
  return s;
}

void require_positive(const std::string& who, const std::string& name, double v) {
  if (!(v > 0) || !std::isfinite(v)) throw InvalidInputError(who, name + " must be positive");
}

uint64_t bounded(std::mt19937_64& rng, uint64_t n) { return rng() % n; }

double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

void check_rotation(const std::string& who, const Eigen::Matrix3d& R, const std::string& what) {
  if (!R.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-8 ||
      R.determinant() <= 0)
    throw InvalidInputError(who, what + " is not a proper rotation matrix");
}

}  // namespace

SyntheticShape make_capsule(const CapsuleOptions& o) {
  const std::string who = "make_capsule";
  require_positive(who, "length", o.length);
  require_positive(who, "radius", o.radius);
  std::vector<SyntheticBone> bones(2);
  bones[0] = {Vec3::Zero(), Vec3(-0.5 * o.length, 0, 0), o.radius, 0};
  bones[1] = {Vec3::Zero(), Vec3(0.5 * o.length, 0, 0), o.radius, 1};
  std::vector<LimbSpec> limbs;
  limbs.push_back(limb_spec(bones, 0, "end0", Vec3::Zero(), o.mesh.blend));
  limbs.push_back(limb_spec(bones, 1, "end1", Vec3::Zero(), o.mesh.blend));
  return build_shape(who, bones, limbs, o.mesh);
}

SyntheticShape make_star(const StarOptions& o) {
  const std::string who = "make_star";
  if (o.arms < 2) throw InvalidInputError(who, "arms must be at least 2");
  require_positive(who, "arm_length", o.arm_length);
  require_positive(who, "arm_radius", o.arm_radius);
  require_positive(who, "hub_radius", o.hub_radius);
  std::vector<SyntheticBone> bones;
  bones.push_back({Vec3::Zero(), Vec3::Zero(), o.hub_radius, -1});
  std::vector<LimbSpec> limbs;
  for (int i = 0; i < o.arms; ++i) {
    Vec3 d;
    if (o.planar) {
      const double a = 2 * M_PI * i / o.arms;
      d = Vec3(std::cos(a), std::sin(a), 0);
    } else {  // Fibonacci sphere
      const double y = 1 - (i + 0.5) * 2.0 / o.arms;
      const double r = std::sqrt(std::max(0.0, 1 - y * y));
      const double phi = i * M_PI * (3 - std::sqrt(5.0));
      d = Vec3(r * std::cos(phi), y, r * std::sin(phi));
    }
    bones.push_back({Vec3::Zero(), (o.hub_radius + o.arm_length) * d, o.arm_radius, i});
  }
  for (int i = 0; i < o.arms; ++i)
    limbs.push_back(limb_spec(bones, i, "arm" + std::to_string(i), Vec3::Zero(), o.mesh.blend));
  return build_shape(who, bones, limbs, o.mesh);
}

namespace {

const char* const kQuadrupedNames[kQuadrupedLimbs] = {
    "head", "tail", "front_left_foot", "front_right_foot", "hind_left_foot", "hind_right_foot"};

std::vector<SyntheticBone> quadruped_bones(const QuadrupedOptions& o, std::vector<Vec3>* joints) {
  const double hl = 0.5 * o.body_length;
  std::vector<SyntheticBone> bones;
  bones.push_back({Vec3(-hl, 0, 0), Vec3(hl, 0, 0), o.body_radius, -1});
  joints->clear();
  // 0: neck + head.
  const Vec3 neck0(hl, 0, 0);
  const Vec3 neck_dir(std::cos(o.pose.neck_angle), std::sin(o.pose.neck_angle), 0);
  const Vec3 neck1 = neck0 + o.neck_length * neck_dir;
  const Vec3 head_dir = rotation_z(-o.head_bend) * neck_dir;
  bones.push_back({neck0, neck1, o.neck_radius, 0});
  bones.push_back({neck1, neck1 + o.head_length * head_dir, o.head_radius, 0});
  joints->push_back(neck0);
  // 1: tail.
  const Vec3 tail0(-hl, 0, 0);
  const Vec3 tail_dir(-std::cos(o.pose.tail_angle), std::sin(o.pose.tail_angle), 0);
  bones.push_back({tail0, tail0 + o.tail_length * tail_dir, o.tail_radius, 1});
  joints->push_back(tail0);
  // 2..5: legs front_left, front_right, hind_left, hind_right.
  const double sx[4] = {1, 1, -1, -1}, sz[4] = {1, -1, 1, -1};
  for (int k = 0; k < 4; ++k) {
    const Vec3 hip(sx[k] * 0.5 * o.leg_spacing, -0.3 * o.body_radius, sz[k] * 0.55 * o.body_radius);
    const double s = o.pose.leg_swing[static_cast<size_t>(k)];
    const Vec3 dir(std::sin(s), -std::cos(s), 0);
    bones.push_back({hip, hip + o.leg_length * dir, o.leg_radius, 2 + k});
    joints->push_back(hip);
  }
  return bones;
}

}  // namespace

SyntheticShape make_quadruped(const QuadrupedOptions& o) {
  const std::string who = "make_quadruped";
  const std::pair<const char*, double> positive[] = {
      {"body_length", o.body_length}, {"body_radius", o.body_radius},
      {"leg_spacing", o.leg_spacing}, {"leg_length", o.leg_length},
      {"leg_radius", o.leg_radius},   {"neck_length", o.neck_length},
      {"neck_radius", o.neck_radius}, {"head_length", o.head_length},
      {"head_radius", o.head_radius}, {"tail_length", o.tail_length},
      {"tail_radius", o.tail_radius}};
  for (const auto& [name, v] : positive) require_positive(who, name, v);
  if (o.leg_spacing > o.body_length)
    throw InvalidInputError(who, "leg_spacing must not exceed body_length (hips inside the body)");
  if (2 * o.leg_radius + o.mesh.blend >= 1.1 * o.body_radius)
    throw InvalidInputError(who, "leg_radius is too large: left and right legs would merge");
  for (double r : {o.leg_radius, o.neck_radius, o.tail_radius})
    if (r >= o.body_radius)
      throw InvalidInputError(who, "limb radii must be smaller than body_radius");
  std::vector<Vec3> joints;
  const auto bones = quadruped_bones(o, &joints);
  std::vector<LimbSpec> limbs;
  for (int l = 0; l < kQuadrupedLimbs; ++l)
    limbs.push_back(
        limb_spec(bones, l, kQuadrupedNames[l], joints[static_cast<size_t>(l)], o.mesh.blend));
  return build_shape(who, bones, limbs, o.mesh);
}

SyntheticShape pose_shape(const SyntheticShape& rest,
                          const std::vector<Eigen::Matrix3d>& limb_rotations) {
  const std::string who = "pose_shape";
  const int nl = static_cast<int>(rest.tips.size());
  if (static_cast<int>(limb_rotations.size()) != nl)
    throw InvalidInputError(who, "got " + std::to_string(limb_rotations.size()) +
                                     " rotations for " + std::to_string(nl) + " limbs");
  if (rest.limb_weights.rows() != rest.mesh.V.rows() || rest.limb_weights.cols() != nl ||
      static_cast<int>(rest.joints.size()) != nl)
    throw InvalidInputError(who, "shape has no skinning weights or joints for its limbs");
  for (int l = 0; l < nl; ++l)
    check_rotation(who, limb_rotations[static_cast<size_t>(l)],
                   "rotation of limb " + std::to_string(l));
  SyntheticShape s = rest;
  const auto move = [&](int l, const Vec3& p) -> Vec3 {
    const Vec3& j = rest.joints[static_cast<size_t>(l)];
    return limb_rotations[static_cast<size_t>(l)] * (p - j) + j;
  };
  for (int i = 0; i < rest.mesh.num_vertices(); ++i) {
    const Vec3 p = rest.mesh.V.row(i).transpose();
    Vec3 q = p;
    for (int l = 0; l < nl; ++l) {
      const double w = rest.limb_weights(i, l);
      if (w > 0) q += w * (move(l, p) - p);
    }
    s.mesh.V.row(i) = q.transpose();
  }
  for (int l = 0; l < nl; ++l)
    s.tips[static_cast<size_t>(l)] = move(l, rest.tips[static_cast<size_t>(l)]);
  for (auto& b : s.bones)
    if (b.limb >= 0 && b.limb < nl) {
      b.a = move(b.limb, b.a);
      b.b = move(b.limb, b.b);
    }
  return s;
}

SyntheticShape pose_quadruped(const SyntheticShape& rest, const QuadrupedOptions& rest_options,
                              const QuadrupedPose& new_pose) {
  if (rest.tip_names.size() != static_cast<size_t>(kQuadrupedLimbs))
    throw InvalidInputError(
        "pose_quadruped",
        "shape is not a quadruped (" + std::to_string(rest.tip_names.size()) + " limbs)");
  for (int l = 0; l < kQuadrupedLimbs; ++l)
    if (rest.tip_names[static_cast<size_t>(l)] != kQuadrupedNames[l])
      throw InvalidInputError("pose_quadruped", "limb " + std::to_string(l) + " is '" +
                                                    rest.tip_names[static_cast<size_t>(l)] +
                                                    "', expected '" + kQuadrupedNames[l] + "'");
  const QuadrupedPose& r = rest_options.pose;
  std::vector<Eigen::Matrix3d> R(kQuadrupedLimbs);
  R[0] = rotation_z(new_pose.neck_angle - r.neck_angle);
  R[1] = rotation_z(-(new_pose.tail_angle - r.tail_angle));
  for (int k = 0; k < 4; ++k)
    R[static_cast<size_t>(2 + k)] = rotation_z(new_pose.leg_swing[static_cast<size_t>(k)] -
                                               r.leg_swing[static_cast<size_t>(k)]);
  return pose_shape(rest, R);
}

TransformedShape transform_shape(const SyntheticShape& shape, const ShapeTransform& tr) {
  const std::string who = "transform_shape";
  check_rotation(who, tr.rotation, "rotation");
  if (!(tr.scale > 0) || !std::isfinite(tr.scale))
    throw InvalidInputError(who, "scale must be positive");
  if (!tr.translation.allFinite()) throw InvalidInputError(who, "translation is not finite");
  const int nv = shape.mesh.num_vertices(), nf = shape.mesh.num_faces();
  TransformedShape out;
  out.vertex_from.resize(static_cast<size_t>(nv));
  out.face_from.resize(static_cast<size_t>(nf));
  for (int i = 0; i < nv; ++i) out.vertex_from[static_cast<size_t>(i)] = i;
  for (int f = 0; f < nf; ++f) out.face_from[static_cast<size_t>(f)] = f;
  std::vector<int> corner_shift(static_cast<size_t>(nf), 0);
  if (tr.permute) {
    std::mt19937_64 rng(tr.seed);
    for (int i = nv - 1; i > 0; --i)
      std::swap(out.vertex_from[static_cast<size_t>(i)],
                out.vertex_from[bounded(rng, static_cast<uint64_t>(i) + 1)]);
    for (int f = nf - 1; f > 0; --f)
      std::swap(out.face_from[static_cast<size_t>(f)],
                out.face_from[bounded(rng, static_cast<uint64_t>(f) + 1)]);
    for (auto& c : corner_shift) c = static_cast<int>(bounded(rng, 3));
  }
  std::vector<int> new_of_old(static_cast<size_t>(nv));
  for (int i = 0; i < nv; ++i)
    new_of_old[static_cast<size_t>(out.vertex_from[static_cast<size_t>(i)])] = i;
  const auto map_point = [&](const Vec3& p) -> Vec3 {
    return tr.scale * (tr.rotation * p) + tr.translation;
  };

  SyntheticShape& s = out.shape;
  s = shape;
  for (int i = 0; i < nv; ++i) {
    const int o = out.vertex_from[static_cast<size_t>(i)];
    s.mesh.V.row(i) = map_point(shape.mesh.V.row(o).transpose()).transpose();
    s.vertex_limb[static_cast<size_t>(i)] = shape.vertex_limb[static_cast<size_t>(o)];
    if (shape.limb_weights.rows() == nv) s.limb_weights.row(i) = shape.limb_weights.row(o);
  }
  for (int f = 0; f < nf; ++f) {
    const int o = out.face_from[static_cast<size_t>(f)];
    const int c = corner_shift[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k)
      s.mesh.F(f, k) = new_of_old[static_cast<size_t>(shape.mesh.F(o, (k + c) % 3))];
  }
  for (auto& t : s.tips) t = map_point(t);
  for (auto& j : s.joints) j = map_point(j);
  for (auto& v : s.tip_vertex) v = new_of_old[static_cast<size_t>(v)];
  for (auto& b : s.bones) {
    b.a = map_point(b.a);
    b.b = map_point(b.b);
    b.radius *= tr.scale;
  }
  s.edge_length *= tr.scale;
  return out;
}

Eigen::Matrix3d random_rotation(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const double u1 = uniform01(rng), u2 = uniform01(rng), u3 = uniform01(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(b * std::cos(2 * M_PI * u3), a * std::sin(2 * M_PI * u2),
                             a * std::cos(2 * M_PI * u2), b * std::sin(2 * M_PI * u3));
  return q.normalized().toRotationMatrix();
}

}  // namespace xparam
