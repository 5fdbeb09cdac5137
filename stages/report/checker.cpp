#include "stages/report/checker.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/color_maps.h"
#include "common/errors.h"

namespace xparam {
namespace {

using Eigen::Vector3d;

// A polygon vertex: barycentric coordinates in the original face and the image position.
struct PolyVertex {
  Vector3d bary;
  Vector3d image;
};
using Polygon = std::vector<PolyVertex>;

PolyVertex lerp(const PolyVertex& a, const PolyVertex& b, double t) {
  return {a.bary + t * (b.bary - a.bary), a.image + t * (b.image - a.image)};
}

// Sutherland-Hodgman: the parts of `poly` with s <= level (below) and s >= level (above),
// where s(v) = (v.image[axis] - origin) / cell.
void clip(const Polygon& poly, int axis, double origin, double cell, double level, Polygon& below,
          Polygon& above) {
  below.clear();
  above.clear();
  const size_t n = poly.size();
  for (size_t i = 0; i < n; ++i) {
    const PolyVertex& p = poly[i];
    const PolyVertex& q = poly[(i + 1) % n];
    const double dp = (p.image[axis] - origin) / cell - level;
    const double dq = (q.image[axis] - origin) / cell - level;
    if (dp <= 0) below.push_back(p);
    if (dp >= 0) above.push_back(p);
    if ((dp < 0 && dq > 0) || (dp > 0 && dq < 0)) {
      const PolyVertex x = lerp(p, q, dp / (dp - dq));
      below.push_back(x);
      above.push_back(x);
    }
  }
  if (below.size() < 3) below.clear();
  if (above.size() < 3) above.clear();
}

void split(const Polygon& poly, int axis, const SolidChecker& ch, int max_planes,
           std::vector<Polygon>& out) {
  if (poly.size() < 3) return;
  if (axis == 3) {
    out.push_back(poly);
    return;
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& v : poly) {
    const double s = (v.image[axis] - ch.origin[axis]) / ch.cell;
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  if (!std::isfinite(lo) || !std::isfinite(hi)) {
    out.push_back(poly);
    return;
  }
  const double first = std::floor(lo) + 1, last = std::ceil(hi) - 1;
  if (last < first || last - first + 1 > max_planes) {
    split(poly, axis + 1, ch, max_planes, out);
    return;
  }
  Polygon rest = poly, below, above;
  for (double level = first; level <= last && rest.size() >= 3; level += 1) {
    clip(rest, axis, ch.origin[axis], ch.cell, level, below, above);
    split(below, axis + 1, ch, max_planes, out);
    rest.swap(above);
  }
  split(rest, axis + 1, ch, max_planes, out);
}

}  // namespace

Eigen::Vector3i SolidChecker::cell_index(const Vector3d& p) const {
  Eigen::Vector3i c;
  for (int k = 0; k < 3; ++k) {
    const double s = std::floor((p[k] - origin[k]) / cell);
    c[k] = static_cast<int>(std::max(-1e9, std::min(1e9, s)));
  }
  return c;
}

int SolidChecker::parity(const Vector3d& p) const {
  const Eigen::Vector3i c = cell_index(p);
  const long sum = static_cast<long>(c[0]) + c[1] + c[2];
  return static_cast<int>(((sum % 2) + 2) % 2);
}

Vector3d SolidChecker::cell_color(const Eigen::Vector3i& c) const {
  const long sum = static_cast<long>(c[0]) + c[1] + c[2];
  if (((sum % 2) + 2) % 2 == 0) return light;
  if (!coded) return dark;
  const double centre = origin[axis] + (c[axis] + 0.5) * cell;
  const double span = axis_hi - axis_lo;
  const double t = span > 0 ? std::clamp((centre - axis_lo) / span, 0.0, 1.0) : 0.5;
  return hsv_to_rgb(0.70 * t, 0.80, 0.78);
}

Vector3d SolidChecker::color(const Vector3d& p) const { return cell_color(cell_index(p)); }

SolidChecker make_solid_checker(const Mesh& target, double repeat, bool coded) {
  if (!(repeat > 0)) throw AlgorithmError("make_solid_checker: repeat must be > 0");
  if (target.num_vertices() == 0) throw AlgorithmError("make_solid_checker: empty mesh");
  SolidChecker ch;
  const Vector3d lo = target.V.colwise().minCoeff().transpose();
  const Vector3d hi = target.V.colwise().maxCoeff().transpose();
  const double diag = (hi - lo).norm();
  ch.origin = lo;
  ch.cell = diag > 0 ? diag / repeat : 1.0;
  ch.coded = coded;
  (hi - lo).maxCoeff(&ch.axis);
  ch.axis_lo = lo[ch.axis];
  ch.axis_hi = hi[ch.axis];
  return ch;
}

Eigen::MatrixXd vertex_normals(const Mesh& mesh) {
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(mesh.num_vertices(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                   c = mesh.V.row(mesh.F(f, 2));
    const Vector3d n = (b - a).cross(c - a);  // length = 2 area
    for (int k = 0; k < 3; ++k) N.row(mesh.F(f, k)) += n.transpose();
  }
  for (int i = 0; i < N.rows(); ++i) {
    const double len = N.row(i).norm();
    if (len > 0) N.row(i) /= len;
  }
  return N;
}

ShadedSoup checker_soup(const Mesh& mesh, const Eigen::MatrixXd& image, const SolidChecker& ch,
                        int max_planes) {
  if (image.rows() != mesh.num_vertices() || image.cols() != 3)
    throw AlgorithmError("checker_soup: image has " + std::to_string(image.rows()) +
                         " rows, the mesh has " + std::to_string(mesh.num_vertices()) +
                         " vertices");
  const Eigen::MatrixXd VN = vertex_normals(mesh);
  std::vector<Vector3d> V, N, A;
  std::vector<int> face;
  std::vector<Polygon> pieces;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    Polygon tri(3);
    for (int k = 0; k < 3; ++k) {
      tri[static_cast<size_t>(k)].bary = Vector3d::Unit(k);
      tri[static_cast<size_t>(k)].image = image.row(mesh.F(f, k)).transpose();
    }
    pieces.clear();
    split(tri, 0, ch, max_planes, pieces);
    const Vector3d p[3] = {mesh.V.row(mesh.F(f, 0)), mesh.V.row(mesh.F(f, 1)),
                           mesh.V.row(mesh.F(f, 2))};
    const Vector3d q[3] = {VN.row(mesh.F(f, 0)), VN.row(mesh.F(f, 1)), VN.row(mesh.F(f, 2))};
    for (const Polygon& poly : pieces) {
      Vector3d centroid = Vector3d::Zero();
      for (const auto& v : poly) centroid += v.image;
      centroid /= static_cast<double>(poly.size());
      const Vector3d colour = ch.color(centroid);
      auto put = [&](const PolyVertex& v) {
        V.push_back(v.bary[0] * p[0] + v.bary[1] * p[1] + v.bary[2] * p[2]);
        Vector3d n = v.bary[0] * q[0] + v.bary[1] * q[1] + v.bary[2] * q[2];
        if (n.norm() > 0) n.normalize();
        N.push_back(n);
        A.push_back(colour);
      };
      for (size_t k = 1; k + 1 < poly.size(); ++k) {
        put(poly[0]);
        put(poly[k]);
        put(poly[k + 1]);
        face.push_back(f);
      }
    }
  }
  ShadedSoup s;
  const Eigen::Index n = static_cast<Eigen::Index>(V.size());
  s.V.resize(n, 3);
  s.N.resize(n, 3);
  s.albedo.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    s.V.row(i) = V[static_cast<size_t>(i)].transpose();
    s.N.row(i) = N[static_cast<size_t>(i)].transpose();
    s.albedo.row(i) = A[static_cast<size_t>(i)].transpose();
  }
  s.face = std::move(face);
  return s;
}

ShadedSoup face_color_soup(const Mesh& mesh, const Eigen::MatrixXd& face_colors) {
  return subdivided_soup(
      mesh, 1, [&](int f, const Vector3d&) -> Vector3d { return face_colors.row(f).transpose(); });
}

RenderMesh shade_soup(const ShadedSoup& soup, const View& view, const RenderOptions& o) {
  // The rasterizer's camera basis and headlight (see common/rasterizer.cpp).
  const Vector3d back = view.toward_camera.normalized();
  Vector3d up = view.up - view.up.dot(back) * back;
  if (!(up.norm() > 1e-9)) {
    const Vector3d alt = std::abs(back.y()) < 0.9 ? Vector3d::UnitY() : Vector3d(0, 0, -1);
    up = alt - alt.dot(back) * back;
  }
  up.normalize();
  const Vector3d right = up.cross(back);
  const Vector3d L = Vector3d(-0.35, 0.45, 1.0).normalized();
  const Vector3d H = (L + Vector3d::UnitZ()).normalized();

  RenderMesh m;
  m.V = soup.V;
  const Eigen::Index T = static_cast<Eigen::Index>(soup.face.size());
  m.F.resize(T, 3);
  for (Eigen::Index t = 0; t < T; ++t) m.F.row(t) << 3 * t, 3 * t + 1, 3 * t + 2;
  m.vertex_colors.resize(soup.V.rows(), 3);
  for (Eigen::Index i = 0; i < soup.V.rows(); ++i) {
    const Vector3d nw = soup.N.row(i).transpose();
    Vector3d n(right.dot(nw), up.dot(nw), back.dot(nw));
    if (!(n.norm() > 0)) n = Vector3d::UnitZ();
    if (n.z() < 0) n = -n;
    const double d = std::max(0.0, n.dot(L));
    const double s = d > 0 ? std::pow(std::max(0.0, n.dot(H)), o.shininess) : 0.0;
    const Vector3d c = soup.albedo.row(i).transpose() * (o.ambient + o.diffuse * d) +
                       Vector3d::Constant(o.specular * s);
    m.vertex_colors.row(i) = c.cwiseMax(0.0).cwiseMin(1.0).transpose();
  }
  m.shading = Shading::kUnlit;
  return m;
}

}  // namespace xparam
