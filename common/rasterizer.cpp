#include "common/rasterizer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "common/atomic_write.h"

// stb_image_write with internal linkage, so that another translation unit may include its own
// copy without clashing symbols.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace xparam {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::Vector3f;

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// 5x7 bitmap font: 7 rows of 5 columns, '#' = ink.

struct Glyph {
  char c;
  const char* rows;  // 35 characters, row-major
};

const Glyph kGlyphs[] = {
    {'0', ".###.#...##..###.#.###..##...#.###."}, {'1', "..#...##....#....#....#....#...###."},
    {'2', ".###.#...#....#...#...#...#...#####"}, {'3', "#####...#...#.....#.....##...#.###."},
    {'4', "...#...##..#.#.#..#.#####...#....#."}, {'5', "######....####.....#....##...#.###."},
    {'6', "..##..#...#....####.#...##...#.###."}, {'7', "#####....#...#...#...#....#....#..."},
    {'8', ".###.#...##...#.###.#...##...#.###."}, {'9', ".###.#...##...#.####....#...#..##.."},
    {'A', ".###.#...##...#######...##...##...#"}, {'B', "####.#...##...#####.#...##...#####."},
    {'C', ".###.#...##....#....#....#...#.###."}, {'D', "###..#..#.#...##...##...##..#.###.."},
    {'E', "######....#....####.#....#....#####"}, {'F', "######....#....####.#....#....#...."},
    {'G', ".###.#...##....#.####...##...#.####"}, {'H', "#...##...##...#######...##...##...#"},
    {'I', ".###...#....#....#....#....#...###."}, {'J', "..###...#....#....#....##..#..##..."},
    {'K', "#...##..#.#.#..##...#.#..#..#.#...#"}, {'L', "#....#....#....#....#....#....#####"},
    {'M', "#...###.###.#.##.#.##...##...##...#"}, {'N', "#...##...###..##.#.##..###...##...#"},
    {'O', ".###.#...##...##...##...##...#.###."}, {'P', "####.#...##...#####.#....#....#...."},
    {'Q', ".###.#...##...##...##.#.##..#..##.#"}, {'R', "####.#...##...#####.#.#..#..#.#...#"},
    {'S', ".#####....#.....###.....#....#####."}, {'T', "#####..#....#....#....#....#....#.."},
    {'U', "#...##...##...##...##...##...#.###."}, {'V', "#...##...##...##...##...#.#.#...#.."},
    {'W', "#...##...##...##.#.##.#.##.#..#.#.."}, {'X', "#...##...#.#.#...#...#.#.#...##...#"},
    {'Y', "#...##...#.#.#...#....#....#....#.."}, {'Z', "#####....#...#...#...#...#....#####"},
    {'-', "...............#####..............."}, {'+', ".......#....#..#####..#....#......."},
    {'.', ".........................##...##..."}, {',', "......................##...##..#..."},
    {':', "......##...##.........##...##......"}, {'/', ".........#...#...#...#...#........."},
    {'_', "..............................#####"}, {'#', ".#.#..#.#.#####.#.#.#####.#.#..#.#."},
    {'%', "##...##..#...#...#...#...#..##...##"}, {'(', "...#...#...#....#....#.....#.....#."},
    {')', ".#.....#.....#....#....#...#...#..."}, {'=', "..........#####.....#####.........."},
    {' ', "..................................."}, {'?', ".###.#...#....#...#...#.........#.."},
};

const char* glyph_rows(char c) {
  if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  for (const Glyph& g : kGlyphs)
    if (g.c == c) return g.rows;
  return glyph_rows('?');
}

// ---------------------------------------------------------------------------------------------
// Camera.

struct Basis {
  Vector3d right, up, back;  // back: toward the camera
};

Basis camera_basis(const View& view) {
  Basis b;
  if (!(view.toward_camera.norm() > 0))
    throw std::invalid_argument("render: view \"" + view.name + "\" has no direction");
  b.back = view.toward_camera.normalized();
  Vector3d up = view.up - view.up.dot(b.back) * b.back;
  if (!(up.norm() > 1e-9 * view.up.norm()) || !(up.norm() > 0)) {
    // Up parallel to the view direction: fall back to another world axis.
    Vector3d alt = std::abs(b.back.y()) < 0.9 ? Vector3d::UnitY() : Vector3d(0, 0, -1);
    up = alt - alt.dot(b.back) * b.back;
  }
  b.up = up.normalized();
  b.right = b.up.cross(b.back);
  return b;
}

/// Extent of the scene in the camera's (right, up) plane.
struct Extent {
  double x0 = kInf, x1 = -kInf, y0 = kInf, y1 = -kInf;
  bool valid() const { return x0 <= x1 && y0 <= y1; }
  void add(const Basis& b, const Vector3d& p) {
    if (!p.allFinite()) return;
    const double x = b.right.dot(p), y = b.up.dot(p);
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
};

Extent scene_extent(const RenderScene& scene, const Basis& b,
                    const std::optional<Eigen::AlignedBox3d>& box) {
  Extent e;
  if (box && !box->isEmpty()) {
    for (int k = 0; k < 8; ++k)
      e.add(b, box->corner(static_cast<Eigen::AlignedBox3d::CornerType>(k)));
    return e;
  }
  for (const auto& m : scene.meshes)
    for (int i = 0; i < m.V.rows(); ++i) e.add(b, m.V.row(i).transpose());
  for (const auto& l : scene.lines)
    for (int i = 0; i < l.P.rows(); ++i) e.add(b, l.P.row(i).transpose());
  for (const auto& p : scene.points)
    for (int i = 0; i < p.P.rows(); ++i) e.add(b, p.P.row(i).transpose());
  for (const auto& l : scene.labels) e.add(b, l.position);
  return e;
}

/// Largest scale (pixels per world unit) that fits `e` into a w x h panel with `margin`.
double fit_scale(const Extent& e, int w, int h, double margin) {
  if (!e.valid()) return 1.0;
  const double uw = std::max(1.0, w * (1.0 - 2.0 * margin)),
               uh = std::max(1.0, h * (1.0 - 2.0 * margin));
  const double ex = e.x1 - e.x0, ey = e.y1 - e.y0;
  double s = kInf;
  if (ex > 0) s = std::min(s, uw / ex);
  if (ey > 0) s = std::min(s, uh / ey);
  return std::isfinite(s) ? s : 1.0;
}

struct Camera {
  Basis basis;
  double scale = 1;       // samples per world unit
  double ox = 0, oy = 0;  // sample coordinates of the world origin's projection
  /// (x, y) in samples (y down), z = depth toward the camera (larger is nearer).
  Vector3d project(const Vector3d& p) const {
    return Vector3d(ox + scale * basis.right.dot(p), oy - scale * basis.up.dot(p),
                    basis.back.dot(p));
  }
};

Camera make_camera(const Basis& b, const Extent& e, double pixel_scale, int w, int h, int ss) {
  Camera c;
  c.basis = b;
  c.scale = pixel_scale * ss;
  const double cx = e.valid() ? 0.5 * (e.x0 + e.x1) : 0, cy = e.valid() ? 0.5 * (e.y0 + e.y1) : 0;
  c.ox = 0.5 * w * ss - c.scale * cx;
  c.oy = 0.5 * h * ss + c.scale * cy;
  return c;
}

// ---------------------------------------------------------------------------------------------
// Scene preparation (view independent).

struct PreparedMesh {
  const RenderMesh* mesh = nullptr;
  Eigen::MatrixXd vertex_normals;         // #V by 3, unit (zero for isolated vertices)
  Eigen::MatrixXd face_normals;           // #F by 3, unit (zero for degenerate faces)
  std::vector<std::array<int, 2>> edges;  // unique, sorted (wireframe only)
};

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("render: " + what);
}

void validate(const RenderScene& scene) {
  for (size_t k = 0; k < scene.meshes.size(); ++k) {
    const RenderMesh& m = scene.meshes[k];
    const std::string name = "mesh " + std::to_string(k);
    require(m.V.cols() == 3 || m.V.rows() == 0, name + ": V must be #V by 3");
    require(m.F.cols() == 3 || m.F.rows() == 0, name + ": F must be #F by 3");
    for (int f = 0; f < m.F.rows(); ++f)
      for (int j = 0; j < 3; ++j)
        require(m.F(f, j) >= 0 && m.F(f, j) < m.V.rows(),
                name + ": face " + std::to_string(f) + " references vertex " +
                    std::to_string(m.F(f, j)) + " of " + std::to_string(m.V.rows()));
    require(m.vertex_colors.size() == 0 ||
                (m.vertex_colors.rows() == m.V.rows() && m.vertex_colors.cols() == 3),
            name + ": vertex_colors must be #V by 3");
    require(m.face_colors.size() == 0 ||
                (m.face_colors.rows() == m.F.rows() && m.face_colors.cols() == 3),
            name + ": face_colors must be #F by 3");
    require(m.checker_cells <= 0 || (m.uv.rows() == m.V.rows() && m.uv.cols() == 2),
            name + ": a checkerboard needs uv #V by 2");
  }
  for (size_t k = 0; k < scene.lines.size(); ++k) {
    const RenderLines& l = scene.lines[k];
    const std::string name = "line set " + std::to_string(k);
    require(l.P.cols() == 3 || l.P.rows() == 0, name + ": P must be #P by 3");
    require(l.E.cols() == 2 || l.E.rows() == 0, name + ": E must be #E by 2");
    for (int e = 0; e < l.E.rows(); ++e)
      for (int j = 0; j < 2; ++j)
        require(l.E(e, j) >= 0 && l.E(e, j) < l.P.rows(),
                name + ": segment " + std::to_string(e) + " references point " +
                    std::to_string(l.E(e, j)) + " of " + std::to_string(l.P.rows()));
    require(l.colors.size() == 0 || (l.colors.rows() == l.E.rows() && l.colors.cols() == 3),
            name + ": colors must be #E by 3");
  }
  for (size_t k = 0; k < scene.points.size(); ++k) {
    const RenderPoints& p = scene.points[k];
    const std::string name = "point set " + std::to_string(k);
    require(p.P.cols() == 3 || p.P.rows() == 0, name + ": P must be #P by 3");
    require(p.colors.size() == 0 || (p.colors.rows() == p.P.rows() && p.colors.cols() == 3),
            name + ": colors must be #P by 3");
  }
}

PreparedMesh prepare(const RenderMesh& m) {
  PreparedMesh pm;
  pm.mesh = &m;
  pm.vertex_normals = Eigen::MatrixXd::Zero(m.V.rows(), 3);
  pm.face_normals = Eigen::MatrixXd::Zero(m.F.rows(), 3);
  for (int f = 0; f < m.F.rows(); ++f) {
    const Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    const Vector3d n = (b - a).cross(c - a);  // length = 2 * area: area weighting
    for (int j = 0; j < 3; ++j) pm.vertex_normals.row(m.F(f, j)) += n.transpose();
    const double len = n.norm();
    if (len > 0) pm.face_normals.row(f) = (n / len).transpose();
  }
  for (int i = 0; i < m.V.rows(); ++i) {
    const double len = pm.vertex_normals.row(i).norm();
    if (len > 0) pm.vertex_normals.row(i) /= len;
  }
  if (m.wireframe) {
    pm.edges.reserve(static_cast<size_t>(m.F.rows()) * 3);
    for (int f = 0; f < m.F.rows(); ++f)
      for (int j = 0; j < 3; ++j) {
        int a = m.F(f, j), b = m.F(f, (j + 1) % 3);
        if (a > b) std::swap(a, b);
        if (a != b) pm.edges.push_back({a, b});
      }
    std::sort(pm.edges.begin(), pm.edges.end());
    pm.edges.erase(std::unique(pm.edges.begin(), pm.edges.end()), pm.edges.end());
  }
  return pm;
}

// ---------------------------------------------------------------------------------------------
// Sample buffers of one panel.

class Raster {
 public:
  Raster(int w, int h, const Vector3d& bg, bool transparent)
      : w_(w),
        h_(h),
        color_(static_cast<size_t>(w) * h),
        alpha_(static_cast<size_t>(w) * h),
        depth_(static_cast<size_t>(w) * h, -kInf),
        top_(static_cast<size_t>(w) * h, -kInf) {
    const Vector3f b = transparent ? Vector3f(Vector3f::Zero()) : Vector3f(bg.cast<float>());
    std::fill(color_.begin(), color_.end(), b);
    std::fill(alpha_.begin(), alpha_.end(), transparent ? 0.0f : 1.0f);
  }
  int width() const { return w_; }
  int height() const { return h_; }
  double& depth(size_t i) { return depth_[i]; }
  double& top(size_t i) { return top_[i]; }
  void set(size_t i, const Vector3d& c) {
    color_[i] = c.cast<float>();
    alpha_[i] = 1.0f;
  }
  void blend(size_t i, const Vector3d& c, double a) {
    const float af = static_cast<float>(a);
    color_[i] = af * c.cast<float>() + (1.0f - af) * color_[i];
    alpha_[i] = af + (1.0f - af) * alpha_[i];
  }
  /// Box-filters ss x ss samples into each pixel of `out` (out.width * ss == width()).
  void resolve(Image& out, int ss, const Vector3d& bg, bool transparent) const {
    const float inv = 1.0f / static_cast<float>(ss * ss);
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < out.width; ++x) {
        Vector3f c = Vector3f::Zero();
        float a = 0;
        for (int sy = 0; sy < ss; ++sy)
          for (int sx = 0; sx < ss; ++sx) {
            const size_t i = static_cast<size_t>(y * ss + sy) * w_ + (x * ss + sx);
            c += color_[i];
            a += alpha_[i];
          }
        c *= inv;
        a *= inv;
        if (transparent) c = a > 0 ? Vector3f(c / a) : Vector3f(bg.cast<float>());
        std::uint8_t* p = out.at(x, y);
        for (int k = 0; k < 3; ++k)
          p[k] = static_cast<std::uint8_t>(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255.0f));
        p[3] = static_cast<std::uint8_t>(std::lround(std::clamp(a, 0.0f, 1.0f) * 255.0f));
      }
  }

 private:
  int w_, h_;
  std::vector<Vector3f> color_;
  std::vector<float> alpha_;
  std::vector<double> depth_;
  std::vector<double> top_;
};

// Edge function: twice the signed area of (p, q, r).
inline double edge(double px, double py, double qx, double qy, double rx, double ry) {
  return (qx - px) * (ry - py) - (qy - py) * (rx - px);
}
// Tie rule for samples exactly on an edge p->q of a positively oriented triangle: the edge
// is owned by exactly one of the two triangles that share it.
inline bool owns_edge(const Vector3d& p, const Vector3d& q) {
  const double dx = q.x() - p.x(), dy = q.y() - p.y();
  return dy < 0 || (dy == 0 && dx > 0);
}

/// The sample columns (or rows) [i0, i1] of the interval [lo, hi] clipped to [0, n-1]; false
/// when empty. Safe for huge or non-finite bounds.
inline bool pixel_range(double lo, double hi, int n, int& i0, int& i1) {
  if (!(lo <= hi) || hi < 0 || lo > n) return false;
  i0 = static_cast<int>(std::floor(std::max(lo, 0.0)));
  i1 = static_cast<int>(std::ceil(std::min(hi, static_cast<double>(n - 1))));
  i1 = std::min(i1, n - 1);
  return i0 <= i1;
}

/// Calls fn(sample index, l0, l1, l2, depth) for every sample centre covered by the projected
/// triangle (a, b, c); l are barycentric weights of a, b, c.
template <typename Fn>
void raster_triangle(const Vector3d& a, const Vector3d& b, const Vector3d& c, int w, int h,
                     Fn&& fn) {
  const double area = edge(a.x(), a.y(), b.x(), b.y(), c.x(), c.y());
  if (!(std::abs(area) > 0) || !std::isfinite(area)) return;
  // Positive orientation: swap b and c, remembering which weight belongs to which vertex.
  const bool flip = area < 0;
  const Vector3d& B = flip ? c : b;
  const Vector3d& C = flip ? b : c;
  const double inv = 1.0 / std::abs(area);
  int x0, x1, y0, y1;
  if (!pixel_range(std::min({a.x(), b.x(), c.x()}), std::max({a.x(), b.x(), c.x()}), w, x0, x1) ||
      !pixel_range(std::min({a.y(), b.y(), c.y()}), std::max({a.y(), b.y(), c.y()}), h, y0, y1))
    return;
  const bool own0 = owns_edge(B, C), own1 = owns_edge(C, a), own2 = owns_edge(a, B);
  for (int y = y0; y <= y1; ++y) {
    const double py = y + 0.5;
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5;
      const double w0 = edge(B.x(), B.y(), C.x(), C.y(), px, py);
      const double w1 = edge(C.x(), C.y(), a.x(), a.y(), px, py);
      const double w2 = edge(a.x(), a.y(), B.x(), B.y(), px, py);
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      if ((w0 == 0 && !own0) || (w1 == 0 && !own1) || (w2 == 0 && !own2)) continue;
      const double la = w0 * inv, lB = w1 * inv, lC = w2 * inv;
      const double lb = flip ? lC : lB, lc = flip ? lB : lC;
      const double z = la * a.z() + lb * b.z() + lc * c.z();
      fn(static_cast<size_t>(y) * w + x, la, lb, lc, z);
    }
  }
}

/// Calls fn(sample index, t, dist2) for every sample centre within `r` of segment a-b (2D).
template <typename Fn>
void raster_capsule(const Vector3d& a, const Vector3d& b, double r, int w, int h, Fn&& fn) {
  if (!a.allFinite() || !b.allFinite()) return;
  int x0, x1, y0, y1;
  if (!pixel_range(std::min(a.x(), b.x()) - r, std::max(a.x(), b.x()) + r, w, x0, x1) ||
      !pixel_range(std::min(a.y(), b.y()) - r, std::max(a.y(), b.y()) + r, h, y0, y1))
    return;
  const double dx = b.x() - a.x(), dy = b.y() - a.y(), len2 = dx * dx + dy * dy;
  const double r2 = r * r;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5 - a.x(), py = y + 0.5 - a.y();
      double t = len2 > 0 ? (px * dx + py * dy) / len2 : 0.0;
      t = std::clamp(t, 0.0, 1.0);
      const double ex = px - t * dx, ey = py - t * dy, d2 = ex * ex + ey * ey;
      if (d2 <= r2) fn(static_cast<size_t>(y) * w + x, t, d2);
    }
}

// ---------------------------------------------------------------------------------------------
// Drawing one panel.

struct Light {
  Vector3d L, H;  // camera coordinates (x right, y up, z toward the camera)
  double ambient, diffuse, specular, shininess;
  Vector3d shade(const Vector3d& albedo, Vector3d n) const {
    if (n.z() < 0) n = -n;  // two-sided
    const double d = std::max(0.0, n.dot(L));
    const double s = d > 0 ? std::pow(std::max(0.0, n.dot(H)), shininess) : 0.0;
    return albedo * (ambient + diffuse * d) + Vector3d::Constant(specular * s);
  }
};

class PanelRenderer {
 public:
  PanelRenderer(const std::vector<PreparedMesh>& meshes, const RenderScene& scene,
                const Camera& cam, const RenderOptions& o, int w, int h)
      : meshes_(meshes),
        scene_(scene),
        cam_(cam),
        o_(o),
        ss_(o.supersample),
        raster_(w * o.supersample, h * o.supersample, o.background, o.transparent_background) {
    light_.L = Vector3d(-0.35, 0.45, 1.0).normalized();
    light_.H = (light_.L + Vector3d::UnitZ()).normalized();
    light_.ambient = o.ambient;
    light_.diffuse = o.diffuse;
    light_.specular = o.specular;
    light_.shininess = o.shininess;
  }

  void draw_all() {
    projected_.resize(meshes_.size());
    for (size_t k = 0; k < meshes_.size(); ++k) project_mesh(k);
    for (size_t k = 0; k < meshes_.size(); ++k)
      if (meshes_[k].mesh->alpha >= 1.0) draw_opaque(k);
    for (size_t k = 0; k < meshes_.size(); ++k)
      if (meshes_[k].mesh->alpha >= 1.0) draw_wireframe(k);
    for (const auto& l : scene_.lines)
      if (!l.on_top) draw_lines(l);
    for (const auto& p : scene_.points)
      if (!p.on_top) draw_points(p);
    draw_translucent();
    for (size_t k = 0; k < meshes_.size(); ++k)
      if (meshes_[k].mesh->alpha < 1.0) draw_wireframe(k);
    for (const auto& l : scene_.lines)
      if (l.on_top) draw_lines(l);
    for (const auto& p : scene_.points)
      if (p.on_top) draw_points(p);
  }

  Image resolve(int w, int h) const {
    Image img(w, h);
    raster_.resolve(img, ss_, o_.background, o_.transparent_background);
    return img;
  }

 private:
  struct Projected {
    std::vector<Vector3d> screen;   // per vertex: sample x, y, depth
    std::vector<Vector3d> normals;  // per vertex, camera coordinates
  };

  Vector3d to_camera(const Vector3d& n) const {
    return Vector3d(cam_.basis.right.dot(n), cam_.basis.up.dot(n), cam_.basis.back.dot(n));
  }

  void project_mesh(size_t k) {
    const RenderMesh& m = *meshes_[k].mesh;
    Projected& p = projected_[k];
    p.screen.resize(static_cast<size_t>(m.V.rows()));
    p.normals.resize(static_cast<size_t>(m.V.rows()));
    for (int i = 0; i < m.V.rows(); ++i) {
      p.screen[static_cast<size_t>(i)] = cam_.project(m.V.row(i).transpose());
      Vector3d n = to_camera(meshes_[k].vertex_normals.row(i).transpose());
      if (!(n.squaredNorm() > 0)) n = Vector3d::UnitZ();
      p.normals[static_cast<size_t>(i)] = n;
    }
  }

  /// Shaded colour of face f of mesh k at barycentric (l0, l1, l2).
  Vector3d fragment(size_t k, int f, double l0, double l1, double l2) const {
    const PreparedMesh& pm = meshes_[k];
    const RenderMesh& m = *pm.mesh;
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    Vector3d albedo;
    if (m.face_colors.rows() > 0)
      albedo = m.face_colors.row(f).transpose();
    else if (m.vertex_colors.rows() > 0)
      albedo = l0 * m.vertex_colors.row(a).transpose() + l1 * m.vertex_colors.row(b).transpose() +
               l2 * m.vertex_colors.row(c).transpose();
    else
      albedo = m.color;
    if (m.checker_cells > 0) {
      const double u = l0 * m.uv(a, 0) + l1 * m.uv(b, 0) + l2 * m.uv(c, 0);
      const double v = l0 * m.uv(a, 1) + l1 * m.uv(b, 1) + l2 * m.uv(c, 1);
      const long cell = static_cast<long>(std::floor(u * m.checker_cells)) +
                        static_cast<long>(std::floor(v * m.checker_cells));
      if (cell % 2 != 0) albedo *= 1.0 - m.checker_contrast;
    }
    albedo = albedo.cwiseMax(0.0).cwiseMin(1.0);
    if (m.shading == Shading::kUnlit) return albedo;
    Vector3d n;
    if (m.shading == Shading::kFlat) {
      n = to_camera(pm.face_normals.row(f).transpose());
    } else {
      const Projected& p = projected_[k];
      n = l0 * p.normals[static_cast<size_t>(a)] + l1 * p.normals[static_cast<size_t>(b)] +
          l2 * p.normals[static_cast<size_t>(c)];
    }
    const double len = n.norm();
    n = len > 0 ? Vector3d(n / len) : Vector3d::UnitZ();
    return light_.shade(albedo, n);
  }

  void draw_opaque(size_t k) {
    const RenderMesh& m = *meshes_[k].mesh;
    const Projected& p = projected_[k];
    const int w = raster_.width(), h = raster_.height();
    for (int f = 0; f < m.F.rows(); ++f) {
      raster_triangle(p.screen[static_cast<size_t>(m.F(f, 0))],
                      p.screen[static_cast<size_t>(m.F(f, 1))],
                      p.screen[static_cast<size_t>(m.F(f, 2))], w, h,
                      [&](size_t i, double l0, double l1, double l2, double z) {
                        if (!(z > raster_.depth(i))) return;
                        raster_.depth(i) = z;
                        raster_.set(i, fragment(k, f, l0, l1, l2));
                      });
    }
  }

  void draw_translucent() {
    struct Item {
      double depth;
      size_t mesh;
      int face;
    };
    std::vector<Item> items;
    for (size_t k = 0; k < meshes_.size(); ++k) {
      const RenderMesh& m = *meshes_[k].mesh;
      if (m.alpha >= 1.0 || m.alpha <= 0.0) continue;
      const Projected& p = projected_[k];
      for (int f = 0; f < m.F.rows(); ++f) {
        const double z = p.screen[static_cast<size_t>(m.F(f, 0))].z() +
                         p.screen[static_cast<size_t>(m.F(f, 1))].z() +
                         p.screen[static_cast<size_t>(m.F(f, 2))].z();
        if (std::isfinite(z)) items.push_back({z, k, f});
      }
    }
    // Back to front; ties in index order.
    std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
      if (a.depth != b.depth) return a.depth < b.depth;
      if (a.mesh != b.mesh) return a.mesh < b.mesh;
      return a.face < b.face;
    });
    const int w = raster_.width(), h = raster_.height();
    for (const Item& it : items) {
      const RenderMesh& m = *meshes_[it.mesh].mesh;
      const Projected& p = projected_[it.mesh];
      const int f = it.face;
      raster_triangle(p.screen[static_cast<size_t>(m.F(f, 0))],
                      p.screen[static_cast<size_t>(m.F(f, 1))],
                      p.screen[static_cast<size_t>(m.F(f, 2))], w, h,
                      [&](size_t i, double l0, double l1, double l2, double z) {
                        if (!(z > raster_.depth(i))) return;
                        raster_.blend(i, fragment(it.mesh, f, l0, l1, l2), m.alpha);
                      });
    }
  }

  /// World-space depth bias so that lines on a surface win against it.
  double line_bias(double width_px) const { return (2.0 + width_px) * ss_ / cam_.scale; }

  void segment(const Vector3d& a, const Vector3d& b, double width_px, const Vector3d& color,
               bool on_top) {
    const double r = std::max(0.5, 0.5 * width_px * ss_);
    const double bias = on_top ? 0.0 : line_bias(width_px);
    raster_capsule(a, b, r, raster_.width(), raster_.height(), [&](size_t i, double t, double) {
      const double z = a.z() + t * (b.z() - a.z()) + bias;
      double& buf = on_top ? raster_.top(i) : raster_.depth(i);
      if (!(z > buf)) return;
      buf = z;
      raster_.set(i, color);
    });
  }

  void draw_wireframe(size_t k) {
    const PreparedMesh& pm = meshes_[k];
    const RenderMesh& m = *pm.mesh;
    if (!m.wireframe) return;
    const Projected& p = projected_[k];
    for (const auto& e : pm.edges)
      segment(p.screen[static_cast<size_t>(e[0])], p.screen[static_cast<size_t>(e[1])],
              m.wire_width, m.wire_color, false);
  }

  void draw_lines(const RenderLines& l) {
    std::vector<Vector3d> s(static_cast<size_t>(l.P.rows()));
    for (int i = 0; i < l.P.rows(); ++i)
      s[static_cast<size_t>(i)] = cam_.project(l.P.row(i).transpose());
    for (int e = 0; e < l.E.rows(); ++e) {
      const Vector3d c = l.colors.rows() > 0 ? Vector3d(l.colors.row(e).transpose()) : l.color;
      segment(s[static_cast<size_t>(l.E(e, 0))], s[static_cast<size_t>(l.E(e, 1))], l.width, c,
              l.on_top);
    }
  }

  void draw_points(const RenderPoints& pts) {
    const double r = std::max(0.5, pts.radius * ss_);
    const double inner = std::max(0.0, r - pts.outline * ss_);
    const double bulge = r / cam_.scale;  // a point occludes like a sphere of its radius
    std::vector<std::pair<double, int>> order;
    std::vector<Vector3d> s(static_cast<size_t>(pts.P.rows()));
    for (int i = 0; i < pts.P.rows(); ++i) {
      s[static_cast<size_t>(i)] = cam_.project(pts.P.row(i).transpose());
      if (s[static_cast<size_t>(i)].allFinite())
        order.emplace_back(s[static_cast<size_t>(i)].z(), i);
    }
    std::sort(order.begin(), order.end());  // far to near, ties by index
    for (const auto& [depth, i] : order) {
      const Vector3d& c = s[static_cast<size_t>(i)];
      const Vector3d fill =
          pts.colors.rows() > 0 ? Vector3d(pts.colors.row(i).transpose()) : pts.color;
      const double z = depth + bulge + (pts.on_top ? 0.0 : line_bias(0));
      raster_capsule(c, c, r, raster_.width(), raster_.height(),
                     [&](size_t idx, double, double d2) {
                       double& buf = pts.on_top ? raster_.top(idx) : raster_.depth(idx);
                       if (!(z >= buf)) return;
                       buf = z;
                       raster_.set(idx, d2 <= inner * inner ? fill : pts.outline_color);
                     });
    }
  }

  const std::vector<PreparedMesh>& meshes_;
  const RenderScene& scene_;
  const Camera& cam_;
  const RenderOptions& o_;
  int ss_;
  Raster raster_;
  Light light_;
  std::vector<Projected> projected_;
};

struct Rect {
  int x0, y0, x1, y1;  // half-open
  long overlap(const Rect& o) const {
    const long w = std::min(x1, o.x1) - std::max(x0, o.x0),
               h = std::min(y1, o.y1) - std::max(y0, o.y0);
    return w > 0 && h > 0 ? w * h : 0;
  }
};

// Labels in index order, each at the first candidate position that overlaps no earlier label
// and stays inside the image, else where it overlaps least. Candidates: the four corners around
// the anchor (upper right first), then the same pushed 2x and 3.5x as far out, then directly
// right / left / above / below.
void draw_labels(Image& img, const RenderScene& scene, const Camera& cam, int ss) {
  std::vector<Rect> placed;
  const Rect inside{0, 0, img.width, img.height};
  for (const RenderLabel& l : scene.labels) {
    if (!l.position.allFinite() || l.text.empty()) continue;
    const Vector3d p = cam.project(l.position);
    const int scale = std::max(1, l.scale);
    const int w = text_width(l.text, scale), h = 7 * scale;
    const double ax = p.x() / ss, ay = p.y() / ss;
    std::vector<std::pair<double, double>> corners;  // top-left corners
    for (double k : {1.0, 2.0, 3.5}) {
      const double ox = k * l.offset.x(), oy = k * l.offset.y();
      corners.insert(corners.end(), {{ax + ox, ay - oy - h},
                                     {ax + ox, ay + oy},
                                     {ax - ox - w, ay - oy - h},
                                     {ax - ox - w, ay + oy}});
    }
    corners.insert(corners.end(), {{ax + 2 * l.offset.x(), ay - 0.5 * h},
                                   {ax - 2 * l.offset.x() - w, ay - 0.5 * h},
                                   {ax - 0.5 * w, ay - 2 * l.offset.y() - h},
                                   {ax - 0.5 * w, ay + 2 * l.offset.y()}});
    long best_cost = -1;
    Rect best{0, 0, 0, 0};
    for (const auto& [cx, cy] : corners) {
      const int x = static_cast<int>(std::lround(cx)), y = static_cast<int>(std::lround(cy));
      const Rect r{x - 3, y - 2, x + w + 3, y + h + 2};  // halo and a gap
      long cost = static_cast<long>(r.x1 - r.x0) * (r.y1 - r.y0) - r.overlap(inside);
      for (const Rect& q : placed) cost += r.overlap(q);
      if (best_cost < 0 || cost < best_cost) {
        best_cost = cost;
        best = r;
      }
      if (cost == 0) break;
    }
    placed.push_back(best);
    draw_text(img, best.x0 + 3, best.y0 + 2, l.text, l.color, scale, l.halo_color);
  }
}

void check_options(const RenderOptions& o, int w, int h) {
  require(w > 0 && h > 0 && w <= 32768 && h <= 32768,
          "image size " + std::to_string(w) + "x" + std::to_string(h) + " out of range");
  require(o.supersample >= 1 && o.supersample <= 8, "supersample must be in 1..8");
  require(o.margin >= 0 && o.margin < 0.5, "margin must be in [0, 0.5)");
}

Image render_panel(const RenderScene& scene, const std::vector<PreparedMesh>& prepared,
                   const Basis& basis, const Extent& extent, double pixel_scale, int w, int h,
                   const RenderOptions& o) {
  const Camera cam = make_camera(basis, extent, pixel_scale, w, h, o.supersample);
  PanelRenderer r(prepared, scene, cam, o, w, h);
  r.draw_all();
  Image img = r.resolve(w, h);
  draw_labels(img, scene, cam, o.supersample);
  return img;
}

std::vector<PreparedMesh> prepare_all(const RenderScene& scene) {
  validate(scene);
  std::vector<PreparedMesh> prepared;
  prepared.reserve(scene.meshes.size());
  for (const auto& m : scene.meshes) prepared.push_back(prepare(m));
  return prepared;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Image::Image(int w, int h, const Eigen::Vector3d& color, double alpha) : width(w), height(h) {
  rgba.resize(4 * static_cast<size_t>(std::max(0, w)) * static_cast<size_t>(std::max(0, h)));
  std::uint8_t c[4];
  for (int k = 0; k < 3; ++k)
    c[k] = static_cast<std::uint8_t>(std::lround(std::clamp(color[k], 0.0, 1.0) * 255.0));
  c[3] = static_cast<std::uint8_t>(std::lround(std::clamp(alpha, 0.0, 1.0) * 255.0));
  for (size_t i = 0; i < rgba.size(); i += 4) std::copy(c, c + 4, &rgba[i]);
}

Eigen::Vector3d Image::rgb(int x, int y) const {
  const std::uint8_t* p = at(x, y);
  return Eigen::Vector3d(p[0], p[1], p[2]) / 255.0;
}

RenderMesh flat_mesh(const Eigen::MatrixXd& UV, const Eigen::MatrixXi& F) {
  if (UV.rows() > 0 && UV.cols() < 2) throw std::invalid_argument("flat_mesh: UV must be #V by 2");
  RenderMesh m;
  m.V = Eigen::MatrixXd::Zero(UV.rows(), 3);
  if (UV.rows() > 0) m.V.leftCols(2) = UV.leftCols(2);
  m.F = F;
  m.color = Vector3d(0.92, 0.92, 0.92);
  m.shading = Shading::kUnlit;
  m.wireframe = true;
  return m;
}

const std::vector<std::string>& view_names() {
  static const std::vector<std::string> names = {"front", "back",   "side", "left",
                                                 "top",   "bottom", "iso"};
  return names;
}

View named_view(const std::string& name) {
  View v;
  v.name = name;
  if (name == "front") {
    v.toward_camera = Vector3d(0, 0, 1);
  } else if (name == "back") {
    v.toward_camera = Vector3d(0, 0, -1);
  } else if (name == "side") {
    v.toward_camera = Vector3d(1, 0, 0);
  } else if (name == "left") {
    v.toward_camera = Vector3d(-1, 0, 0);
  } else if (name == "top") {
    v.toward_camera = Vector3d(0, 1, 0);
    v.up = Vector3d(0, 0, -1);
  } else if (name == "bottom") {
    v.toward_camera = Vector3d(0, -1, 0);
    v.up = Vector3d(0, 0, 1);
  } else if (name == "iso") {
    v.toward_camera = Vector3d(1, 1, 1);
  } else {
    std::string known;
    for (const auto& n : view_names()) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown view \"" + name + "\" (known: " + known + ")");
  }
  return v;
}

std::vector<View> parse_views(const std::string& list) {
  std::vector<View> views;
  size_t start = 0;
  while (true) {
    const size_t end = list.find(',', start);
    std::string item =
        list.substr(start, end == std::string::npos ? std::string::npos : end - start);
    const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    item = b == std::string::npos ? "" : item.substr(b, e - b + 1);
    if (item.empty()) throw std::invalid_argument("empty view name in \"" + list + "\"");
    views.push_back(named_view(item));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return views;
}

Image render_view(const RenderScene& scene, const View& view, int width, int height,
                  const RenderOptions& options) {
  check_options(options, width, height);
  const std::vector<PreparedMesh> prepared = prepare_all(scene);
  const Basis basis = camera_basis(view);
  const Extent extent = scene_extent(scene, basis, options.fit_box);
  const double s = fit_scale(extent, width, height, options.margin);
  return render_panel(scene, prepared, basis, extent, s, width, height, options);
}

Image render_views(const RenderScene& scene, const RenderOptions& o) {
  check_options(o, o.width, o.height);
  require(!o.views.empty(), "no views");
  const std::vector<PreparedMesh> prepared = prepare_all(scene);
  const int n = static_cast<int>(o.views.size());
  std::vector<Basis> bases;
  std::vector<Extent> extents;
  for (const View& v : o.views) {
    bases.push_back(camera_basis(v));
    extents.push_back(scene_extent(scene, bases.back(), o.fit_box));
  }
  // Layout: the column count that gives the largest (common or smallest) scale.
  auto scales_for = [&](int cols) {
    const int rows = (n + cols - 1) / cols;
    const int pw = o.width / cols, ph = o.height / rows;
    std::vector<double> s;
    for (int i = 0; i < n; ++i)
      s.push_back(fit_scale(extents[static_cast<size_t>(i)], pw, ph, o.margin));
    return s;
  };
  int cols = o.columns > 0 ? std::min(o.columns, n) : n;
  if (o.columns <= 0) {
    double best = -1;
    for (int c = n; c >= 1; --c) {
      const auto s = scales_for(c);
      const double score = *std::min_element(s.begin(), s.end());
      if (score > best * (1 + 1e-9)) {
        best = score;
        cols = c;
      }
    }
  }
  const int rows = (n + cols - 1) / cols;
  const int pw = o.width / cols, ph = o.height / rows;
  require(pw > 0 && ph > 0, "image too small for " + std::to_string(n) + " views");
  std::vector<double> scales = scales_for(cols);
  if (o.same_scale) {
    const double s = *std::min_element(scales.begin(), scales.end());
    std::fill(scales.begin(), scales.end(), s);
  }
  Image out(o.width, o.height, o.background, o.transparent_background ? 0.0 : 1.0);
  for (int i = 0; i < n; ++i) {
    const size_t k = static_cast<size_t>(i);
    Image panel = render_panel(scene, prepared, bases[k], extents[k], scales[k], pw, ph, o);
    if (o.view_titles && !o.views[k].name.empty())
      draw_text(panel, 6, 6, o.views[k].name, o.title_color, 2);
    const int row = i / cols, col = i % cols;
    const int in_row = std::min(cols, n - row * cols);
    const int x0 = (o.width - in_row * pw) / 2 + col * pw;  // centre a short last row
    const int y0 = (o.height - rows * ph) / 2 + row * ph;
    blit(out, panel, x0, y0);
  }
  return out;
}

int text_width(const std::string& text, int scale) {
  if (text.empty()) return 0;
  return (6 * static_cast<int>(text.size()) - 1) * std::max(1, scale);
}

void draw_text(Image& img, int x, int y, const std::string& text, const Eigen::Vector3d& color,
               int scale, const std::optional<Eigen::Vector3d>& halo) {
  scale = std::max(1, scale);
  auto fill = [&](int x0, int y0, int x1, int y1, const Vector3d& c) {
    std::uint8_t rgb[3];
    for (int k = 0; k < 3; ++k)
      rgb[k] = static_cast<std::uint8_t>(std::lround(std::clamp(c[k], 0.0, 1.0) * 255.0));
    for (int yy = std::max(0, y0); yy < std::min(img.height, y1); ++yy)
      for (int xx = std::max(0, x0); xx < std::min(img.width, x1); ++xx) {
        std::uint8_t* p = img.at(xx, yy);
        std::copy(rgb, rgb + 3, p);
        p[3] = 255;
      }
  };
  for (int pass = halo ? 0 : 1; pass < 2; ++pass) {
    for (size_t ci = 0; ci < text.size(); ++ci) {
      const char* rows = glyph_rows(text[ci]);
      const int gx = x + static_cast<int>(ci) * 6 * scale;
      for (int r = 0; r < 7; ++r)
        for (int c = 0; c < 5; ++c) {
          if (rows[r * 5 + c] != '#') continue;
          const int px = gx + c * scale, py = y + r * scale;
          if (pass == 0)
            fill(px - 1, py - 1, px + scale + 1, py + scale + 1, *halo);
          else
            fill(px, py, px + scale, py + scale, color);
        }
    }
  }
}

void blit(Image& dst, const Image& src, int x, int y) {
  for (int sy = 0; sy < src.height; ++sy) {
    const int dy = y + sy;
    if (dy < 0 || dy >= dst.height) continue;
    for (int sx = 0; sx < src.width; ++sx) {
      const int dx = x + sx;
      if (dx < 0 || dx >= dst.width) continue;
      std::copy(src.at(sx, sy), src.at(sx, sy) + 4, dst.at(dx, dy));
    }
  }
}

Image compose_grid(const std::vector<Image>& images, int columns, int padding,
                   const Eigen::Vector3d& background) {
  if (images.empty()) return Image();
  const int n = static_cast<int>(images.size());
  const int cols = columns > 0 ? std::min(columns, n) : n;
  const int rows = (n + cols - 1) / cols;
  int cw = 0, ch = 0;
  for (const auto& im : images) {
    cw = std::max(cw, im.width);
    ch = std::max(ch, im.height);
  }
  padding = std::max(0, padding);
  Image out(cols * cw + (cols + 1) * padding, rows * ch + (rows + 1) * padding, background);
  for (int i = 0; i < n; ++i) {
    const Image& im = images[static_cast<size_t>(i)];
    const int r = i / cols, c = i % cols;
    blit(out, im, padding + c * (cw + padding) + (cw - im.width) / 2,
         padding + r * (ch + padding) + (ch - im.height) / 2);
  }
  return out;
}

std::string encode_png(const Image& image) {
  if (image.empty() || image.rgba.size() != 4 * static_cast<size_t>(image.width) * image.height)
    throw std::invalid_argument("encode_png: empty or inconsistent image");
  bool opaque = true;
  for (size_t i = 3; i < image.rgba.size() && opaque; i += 4) opaque = image.rgba[i] == 255;
  std::vector<std::uint8_t> rgb;
  const void* data = image.rgba.data();
  int comp = 4;
  if (opaque) {
    rgb.resize(3 * static_cast<size_t>(image.width) * image.height);
    for (size_t i = 0, j = 0; i < image.rgba.size(); i += 4, j += 3)
      std::copy(&image.rgba[i], &image.rgba[i] + 3, &rgb[j]);
    data = rgb.data();
    comp = 3;
  }
  std::string out;
  auto sink = [](void* ctx, void* bytes, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(bytes),
                                           static_cast<size_t>(size));
  };
  if (!stbi_write_png_to_func(sink, &out, image.width, image.height, comp, data,
                              image.width * comp))
    throw std::runtime_error("encode_png: PNG encoding failed");
  return out;
}

void write_png(const std::string& path, const Image& image) {
  write_file_atomic(path, encode_png(image));
}

}  // namespace xparam
