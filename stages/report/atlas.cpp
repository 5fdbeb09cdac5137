#include "stages/report/atlas.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <locale>
#include <map>
#include <sstream>

#include "common/errors.h"

namespace xparam {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

const Vector3d kBackground(0.6, 0.6, 0.6);
const Vector3d kFanColor(0.5, 0.5, 0.5);
constexpr int kPaddingPx = 6;   // empty texels between a disk and its cell border
constexpr int kDilationPx = 4;  // texels of colour grown outward from each disk
constexpr double kBaryEps = 1e-9;

void set_px(Image& img, int x, int y, const Vector3d& c) {
  std::uint8_t* p = img.at(x, y);
  for (int k = 0; k < 3; ++k)
    p[k] = static_cast<std::uint8_t>(std::lround(255.0 * std::clamp(c[k], 0.0, 1.0)));
  p[3] = 255;
}

// Calls fn(x, y, bary) for every pixel centre inside the triangle (a, b, c) in pixel space.
template <typename Fn>
void raster_uv_triangle(const Vector2d& a, const Vector2d& b, const Vector2d& c, int w, int h,
                        Fn&& fn) {
  const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  if (!(std::abs(area) > 1e-12)) return;
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
  const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
  const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
  const double eps = -1e-9;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const Vector2d p(x + 0.5, y + 0.5);
      const double l1 = ((p - a).x() * (c - a).y() - (p - a).y() * (c - a).x()) / area;
      const double l2 = ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x()) / area;
      const double l0 = 1.0 - l1 - l2;
      if (l0 < eps || l1 < eps || l2 < eps) continue;
      fn(x, y, Vector3d(l0, l1, l2));
    }
}

std::string fmt(double v) {
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(9) << v;
  return s.str();
}

}  // namespace

Vector2d DiskAtlas::texture_coord(int c, const Vector2d& disk) const {
  const DiskChart& ch = charts[static_cast<size_t>(c)];
  const double x = ch.centre_px.x() + ch.radius_px * disk.x();
  const double y = ch.centre_px.y() - ch.radius_px * disk.y();
  return Vector2d(x / width, 1.0 - y / height);
}

DiskAtlas build_disk_atlas(const PartMapSet& maps, const Mesh& target, const SolidChecker& checker,
                           int texture_size) {
  const int n = static_cast<int>(maps.parts.size());
  DiskAtlas atlas;
  atlas.columns = std::max(1, static_cast<int>(std::ceil(std::sqrt(std::max(1, n)))));
  const int rows = std::max(1, (n + atlas.columns - 1) / atlas.columns);
  atlas.cell = std::max(16, texture_size / atlas.columns);
  atlas.width = atlas.cell * atlas.columns;
  atlas.height = atlas.cell * rows;
  atlas.texture = Image(atlas.width, atlas.height, kBackground);
  atlas.no_uv = Vector2d((atlas.width - 1.5) / atlas.width, 1.5 / atlas.height);

  std::map<std::array<int, 3>, int> face_of;
  for (int f = 0; f < target.num_faces(); ++f) {
    std::array<int, 3> key = {target.F(f, 0), target.F(f, 1), target.F(f, 2)};
    std::sort(key.begin(), key.end());
    face_of.emplace(key, f);
  }
  std::vector<char> filled(static_cast<size_t>(atlas.width) * atlas.height, 0);
  for (int c = 0; c < n; ++c) {
    const PartMap& pm = maps.parts[static_cast<size_t>(c)];
    DiskChart ch;
    ch.part = pm.id;
    ch.global_vertex = pm.target_vertices;
    ch.faces = pm.target_faces;
    ch.uv = pm.target_uv;
    const int nl = static_cast<int>(ch.global_vertex.size());
    if (ch.uv.rows() != nl)
      throw AlgorithmError("build_disk_atlas: part " + std::to_string(pm.id) +
                           ": target_uv and target_vertices disagree");
    ch.local_of_vertex.assign(static_cast<size_t>(target.num_vertices()), -1);
    ch.local_of_face.assign(static_cast<size_t>(target.num_faces()), -1);
    for (int l = 0; l < nl; ++l) {
      const int g = ch.global_vertex[static_cast<size_t>(l)];
      if (g >= target.num_vertices())
        throw AlgorithmError("build_disk_atlas: part " + std::to_string(pm.id) +
                             ": target vertex out of range");
      if (g >= 0) ch.local_of_vertex[static_cast<size_t>(g)] = l;
    }
    for (int t = 0; t < ch.faces.rows(); ++t) {
      std::array<int, 3> key;
      bool real = true;
      for (int k = 0; k < 3; ++k) {
        const int l = ch.faces(t, k);
        if (l < 0 || l >= nl)
          throw AlgorithmError("build_disk_atlas: part " + std::to_string(pm.id) +
                               ": local face out of range");
        key[static_cast<size_t>(k)] = ch.global_vertex[static_cast<size_t>(l)];
        real = real && key[static_cast<size_t>(k)] >= 0;
      }
      if (!real) continue;
      std::sort(key.begin(), key.end());
      auto it = face_of.find(key);
      if (it != face_of.end()) ch.local_of_face[static_cast<size_t>(it->second)] = t;
    }
    const int col = c % atlas.columns, row = c / atlas.columns;
    ch.centre_px =
        Vector2d(col * atlas.cell + 0.5 * atlas.cell, row * atlas.cell + 0.5 * atlas.cell);
    ch.radius_px = 0.5 * atlas.cell - kPaddingPx;

    // Bake: every texel of a real triangle gets the checker colour of its surface point.
    for (int t = 0; t < ch.faces.rows(); ++t) {
      Vector2d px[3];
      Vector3d pos[3];
      bool real = true;
      for (int k = 0; k < 3; ++k) {
        const int l = ch.faces(t, k);
        const Vector2d d = ch.uv.row(l).transpose();
        px[k] = Vector2d(ch.centre_px.x() + ch.radius_px * d.x(),
                         ch.centre_px.y() - ch.radius_px * d.y());
        const int g = ch.global_vertex[static_cast<size_t>(l)];
        real = real && g >= 0;
        pos[k] = g >= 0 ? Vector3d(target.V.row(g).transpose()) : Vector3d::Zero();
      }
      raster_uv_triangle(
          px[0], px[1], px[2], atlas.width, atlas.height, [&](int x, int y, const Vector3d& b) {
            const Vector3d colour =
                real ? checker.color(b[0] * pos[0] + b[1] * pos[1] + b[2] * pos[2]) : kFanColor;
            set_px(atlas.texture, x, y, colour);
            filled[static_cast<size_t>(y) * atlas.width + x] = 1;
          });
    }
    atlas.charts.push_back(std::move(ch));
  }
  // Dilation: grow each chart's colours outward so bilinear lookups at the border stay inside.
  for (int it = 0; it < kDilationPx; ++it) {
    std::vector<char> next = filled;
    Image out = atlas.texture;
    for (int y = 0; y < atlas.height; ++y)
      for (int x = 0; x < atlas.width; ++x) {
        if (filled[static_cast<size_t>(y) * atlas.width + x]) continue;
        Vector3d sum = Vector3d::Zero();
        int count = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= atlas.width || yy >= atlas.height) continue;
            if (!filled[static_cast<size_t>(yy) * atlas.width + xx]) continue;
            sum += atlas.texture.rgb(xx, yy);
            ++count;
          }
        if (count == 0) continue;
        set_px(out, x, y, sum / count);
        next[static_cast<size_t>(y) * atlas.width + x] = 1;
      }
    filled.swap(next);
    atlas.texture = std::move(out);
  }
  return atlas;
}

bool chart_coordinates(const DiskChart& chart, const Mesh& target, int face, const Vector3d& bary,
                       Vector2d* disk) {
  if (face < 0 || face >= target.num_faces()) return false;
  Vector2d uv = Vector2d::Zero();
  double wsum = 0;
  for (int k = 0; k < 3; ++k) {
    if (!(bary[k] > kBaryEps)) continue;
    const int l = chart.local_of_vertex[static_cast<size_t>(target.F(face, k))];
    if (l < 0) return false;
    uv += bary[k] * chart.uv.row(l).transpose();
    wsum += bary[k];
  }
  if (!(wsum > 0)) return false;
  *disk = uv / wsum;
  return true;
}

CornerUVs target_corner_uvs(const DiskAtlas& atlas, const Mesh& target,
                            const std::vector<int>& preferred_chart) {
  CornerUVs out;
  const int nf = target.num_faces();
  out.uv.resize(3 * static_cast<Eigen::Index>(nf), 2);
  out.face_chart.assign(static_cast<size_t>(nf), -1);
  const int nc = static_cast<int>(atlas.charts.size());
  for (int f = 0; f < nf; ++f) {
    int chosen = -1;
    const int pref =
        f < static_cast<int>(preferred_chart.size()) ? preferred_chart[static_cast<size_t>(f)] : -1;
    if (pref >= 0 && pref < nc &&
        atlas.charts[static_cast<size_t>(pref)].local_of_face[static_cast<size_t>(f)] >= 0)
      chosen = pref;
    for (int c = 0; c < nc && chosen < 0; ++c)
      if (atlas.charts[static_cast<size_t>(c)].local_of_face[static_cast<size_t>(f)] >= 0)
        chosen = c;
    out.face_chart[static_cast<size_t>(f)] = chosen;
    for (int k = 0; k < 3; ++k) {
      Vector2d t = atlas.no_uv;
      if (chosen >= 0) {
        const DiskChart& ch = atlas.charts[static_cast<size_t>(chosen)];
        const int l = ch.local_of_vertex[static_cast<size_t>(target.F(f, k))];
        t = atlas.texture_coord(chosen, ch.uv.row(l).transpose());
      }
      out.uv.row(3 * f + k) = t.transpose();
    }
    if (chosen < 0) ++out.unmapped;
  }
  return out;
}

CornerUVs source_corner_uvs(const DiskAtlas& atlas, const Mesh& source, const Mesh& target,
                            const SurfaceMap& map, const std::vector<int>& preferred_chart) {
  if (map.size() != source.num_vertices())
    throw AlgorithmError("source_corner_uvs: the map has " + std::to_string(map.size()) +
                         " entries, the source " + std::to_string(source.num_vertices()) +
                         " vertices");
  CornerUVs out;
  const int nf = source.num_faces();
  out.uv.resize(3 * static_cast<Eigen::Index>(nf), 2);
  out.face_chart.assign(static_cast<size_t>(nf), -1);
  const int nc = static_cast<int>(atlas.charts.size());
  for (int f = 0; f < nf; ++f) {
    Vector2d disk[3];
    bool inside[3] = {false, false, false};
    auto corners_in = [&](int c) {
      const DiskChart& ch = atlas.charts[static_cast<size_t>(c)];
      int n = 0;
      for (int k = 0; k < 3; ++k) {
        const int v = source.F(f, k);
        inside[k] = chart_coordinates(ch, target, map.target_face[static_cast<size_t>(v)],
                                      map.bary[static_cast<size_t>(v)], &disk[k]);
        n += inside[k];
      }
      return n;
    };
    int chosen = -1;
    const int pref =
        f < static_cast<int>(preferred_chart.size()) ? preferred_chart[static_cast<size_t>(f)] : -1;
    const bool has_pref = pref >= 0 && pref < nc;
    if (has_pref && corners_in(pref) == 3) chosen = pref;
    for (int c = 0; c < nc && chosen < 0; ++c)
      if (c != pref && corners_in(c) == 3) chosen = c;
    if (chosen < 0) {
      // No chart holds all three images (a face straddling a part boundary wider than the
      // overlap band): the chart holding most of them, the missing corners at the chart vertex
      // nearest to their image.
      int best = -1, best_n = 0;
      auto consider = [&](int c) {
        const int n = corners_in(c);
        if (n > best_n) {
          best_n = n;
          best = c;
        }
      };
      if (has_pref) consider(pref);
      for (int c = 0; c < nc; ++c)
        if (c != pref) consider(c);
      if (best >= 0) {
        chosen = best;
        corners_in(best);
        const DiskChart& ch = atlas.charts[static_cast<size_t>(best)];
        for (int k = 0; k < 3; ++k) {
          if (inside[k]) continue;
          const Vector3d p = map.position[static_cast<size_t>(source.F(f, k))];
          double d2 = std::numeric_limits<double>::infinity();
          for (size_t l = 0; l < ch.global_vertex.size(); ++l) {
            const int g = ch.global_vertex[l];
            if (g < 0) continue;
            const double d = (target.V.row(g).transpose() - p).squaredNorm();
            if (d < d2) {
              d2 = d;
              disk[k] = ch.uv.row(static_cast<Eigen::Index>(l)).transpose();
            }
          }
        }
        ++out.approximated;
      }
    }
    out.face_chart[static_cast<size_t>(f)] = chosen;
    for (int k = 0; k < 3; ++k)
      out.uv.row(3 * f + k) =
          (chosen >= 0 ? atlas.texture_coord(chosen, disk[k]) : atlas.no_uv).transpose();
    if (chosen < 0) ++out.unmapped;
  }
  return out;
}

Vector3d sample_texture(const Image& tex, const Vector2d& uv) {
  if (tex.empty()) return Vector3d::Constant(0.5);
  const double x = std::clamp(uv.x() * tex.width - 0.5, 0.0, tex.width - 1.0);
  const double y = std::clamp((1.0 - uv.y()) * tex.height - 0.5, 0.0, tex.height - 1.0);
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const int x1 = std::min(tex.width - 1, x0 + 1), y1 = std::min(tex.height - 1, y0 + 1);
  const double fx = x - x0, fy = y - y0;
  return (1 - fx) * (1 - fy) * tex.rgb(x0, y0) + fx * (1 - fy) * tex.rgb(x1, y0) +
         (1 - fx) * fy * tex.rgb(x0, y1) + fx * fy * tex.rgb(x1, y1);
}

std::string textured_obj_text(const Mesh& mesh, const CornerUVs& uvs, const std::string& mtl_file,
                              const std::string& material, const std::string& comment) {
  if (uvs.uv.rows() != 3 * static_cast<Eigen::Index>(mesh.num_faces()))
    throw AlgorithmError("textured_obj_text: corner uvs do not match the faces");
  std::string s;
  s.reserve(static_cast<size_t>(mesh.num_vertices()) * 40 + mesh.num_faces() * 100);
  if (!comment.empty()) s += "# " + comment + "\n";
  s += "# " + std::to_string(mesh.num_vertices()) + " vertices, " +
       std::to_string(mesh.num_faces()) + " faces, one vt per face corner\n";
  s += "mtllib " + mtl_file + "\n";
  for (int i = 0; i < mesh.num_vertices(); ++i)
    s += "v " + fmt(mesh.V(i, 0)) + " " + fmt(mesh.V(i, 1)) + " " + fmt(mesh.V(i, 2)) + "\n";
  for (Eigen::Index r = 0; r < uvs.uv.rows(); ++r)
    s += "vt " + fmt(uvs.uv(r, 0)) + " " + fmt(uvs.uv(r, 1)) + "\n";
  s += "usemtl " + material + "\n";
  for (int f = 0; f < mesh.num_faces(); ++f) {
    s += "f";
    for (int k = 0; k < 3; ++k)
      s += " " + std::to_string(mesh.F(f, k) + 1) + "/" + std::to_string(3 * f + k + 1);
    s += "\n";
  }
  return s;
}

std::string textured_mtl_text(const std::string& material, const std::string& texture_file) {
  return "# xparam: solid checker baked into the target's part-disk atlas\n"
         "newmtl " +
         material +
         "\n"
         "Ka 1 1 1\n"
         "Kd 1 1 1\n"
         "Ks 0 0 0\n"
         "d 1\n"
         "illum 1\n"
         "map_Kd " +
         texture_file + "\n";
}

}  // namespace xparam
