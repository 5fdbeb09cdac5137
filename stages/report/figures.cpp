// Building blocks of the report's figures (see report.h).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <locale>
#include <sstream>

#include "common/errors.h"
#include "stages/report/report.h"

namespace xparam {

using Eigen::Vector3d;

Eigen::MatrixXd map_positions(const SurfaceMap& map) {
  Eigen::MatrixXd P(map.size(), 3);
  for (int i = 0; i < map.size(); ++i) P.row(i) = map.position[static_cast<size_t>(i)].transpose();
  return P;
}

std::vector<char> flipped_image_faces(const Mesh& source, const Mesh& target, const SurfaceMap& map,
                                      std::vector<char>* degenerate) {
  const int nf = source.num_faces();
  std::vector<char> flipped(static_cast<size_t>(nf), 0);
  if (degenerate) degenerate->assign(static_cast<size_t>(nf), 0);
  const double diag = bbox_diagonal(target);
  const double tiny = 1e-14 * diag * diag;
  auto face_normal = [&](int f) -> Vector3d {
    if (f < 0 || f >= target.num_faces()) return Vector3d::Zero();
    const Vector3d a = target.V.row(target.F(f, 0)), b = target.V.row(target.F(f, 1)),
                   c = target.V.row(target.F(f, 2));
    const Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    return len > 0 ? Vector3d(n / len) : Vector3d::Zero();
  };
  for (int f = 0; f < nf; ++f) {
    Vector3d p[3];
    Vector3d nt = Vector3d::Zero();
    bool mapped = true;
    for (int k = 0; k < 3; ++k) {
      const int v = source.F(f, k);
      if (v >= map.size() || map.target_face[static_cast<size_t>(v)] < 0) {
        mapped = false;
        break;
      }
      p[k] = map.position[static_cast<size_t>(v)];
      nt += face_normal(map.target_face[static_cast<size_t>(v)]);
    }
    if (!mapped) continue;
    const Vector3d ni = (p[1] - p[0]).cross(p[2] - p[0]);
    if (!(ni.norm() > tiny)) {
      if (degenerate) (*degenerate)[static_cast<size_t>(f)] = 1;
      continue;
    }
    if (ni.dot(nt) < 0) flipped[static_cast<size_t>(f)] = 1;
  }
  return flipped;
}

std::vector<int> face_parts(const Segmentation& seg, int side, int faces) {
  std::vector<int> part(static_cast<size_t>(std::max(0, faces)), -1);
  for (const Part& p : seg.parts) {
    const PartSide& s = side == 0 ? p.source : p.target;
    for (int f : s.core_faces)
      if (f >= 0 && f < faces && part[static_cast<size_t>(f)] < 0)
        part[static_cast<size_t>(f)] = p.id;
  }
  return part;
}

Image titled(const Image& image, const std::string& title) {
  const int bar = 22;
  Image out(image.width, image.height + bar);
  draw_text(out, 6, 5, title, Vector3d(0.2, 0.2, 0.25), 2);
  blit(out, image, 0, bar);
  return out;
}

Image panel_grid(const std::vector<View>& views, const std::vector<std::string>& column_titles,
                 const std::function<RenderScene(int, const View&)>& scene_for, int panel_width,
                 int panel_height, const RenderOptions& render) {
  std::vector<Image> panels;
  for (const View& view : views)
    for (size_t c = 0; c < column_titles.size(); ++c) {
      const RenderScene scene = scene_for(static_cast<int>(c), view);
      Image img = render_view(scene, view, panel_width, panel_height, render);
      std::string title = column_titles[c];
      if (!view.name.empty()) title += " - " + view.name;
      panels.push_back(titled(img, title));
    }
  return compose_grid(panels, static_cast<int>(column_titles.size()), 6);
}

Eigen::VectorXd parse_vertex_values(const std::string& text, const std::string& path) {
  std::vector<double> values;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::string t;
    for (char ch : line)
      if (!std::isspace(static_cast<unsigned char>(ch))) t += ch;
    if (t.empty()) {
      if (hash != std::string::npos) continue;  // comment line
      values.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    std::string lower = t;
    for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (lower == "nan" || lower == "-") {
      values.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != t.size())
      throw InvalidInputError(
          path, "line " + std::to_string(lineno) + ": expected one number, got \"" + t + "\"");
    values.push_back(v);
  }
  return Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

double parse_timing_seconds(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    ls.imbue(std::locale::classic());
    std::string token;
    if (!(ls >> token)) continue;
    std::istringstream ts(token);
    ts.imbue(std::locale::classic());
    double v = 0;
    if (ts >> v && ts.peek() == std::char_traits<char>::eof() && std::isfinite(v) && v >= 0)
      return v;
    return std::numeric_limits<double>::quiet_NaN();
  }
  return std::numeric_limits<double>::quiet_NaN();
}

std::vector<std::string> leading_comments(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] != '#') break;
    line.erase(0, 1);
    if (!line.empty() && line[0] == ' ') line.erase(0, 1);
    out.push_back(line);
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace xparam
