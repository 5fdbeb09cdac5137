#include "stages/transfer/transfer.h"

#include <cctype>
#include <cmath>
#include <iomanip>
#include <limits>
#include <locale>
#include <sstream>

#include "common/errors.h"

namespace xparam {
namespace {

using Eigen::Vector3d;

std::string fmt(double v, int digits) {
  if (std::isnan(v)) return "nan";
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(digits) << v;
  return s.str();
}

// The tokens of a line without its comment.
std::vector<std::string> tokens(std::string line) {
  const size_t hash = line.find('#');
  if (hash != std::string::npos) line.resize(hash);
  std::istringstream in(line);
  std::vector<std::string> t;
  std::string w;
  while (in >> w) t.push_back(w);
  return t;
}

bool parse_double(const std::string& s, double* v) {
  std::string lower = s;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "nan") {
    *v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  std::istringstream in(s);
  in.imbue(std::locale::classic());
  double x = 0;
  in >> x;
  if (in.fail() || !in.eof()) return false;
  *v = x;
  return true;
}

bool parse_int(const std::string& s, long* v) {
  if (s.empty()) return false;
  size_t i = (s[0] == '-' || s[0] == '+') ? 1 : 0;
  if (i == s.size()) return false;
  for (size_t k = i; k < s.size(); ++k)
    if (!std::isdigit(static_cast<unsigned char>(s[k]))) return false;
  try {
    *v = std::stol(s);
  } catch (const std::exception&) {
    return false;
  }
  return true;
}

}  // namespace

Eigen::MatrixXd transfer_vertex_values(const SurfaceMap& map, const Mesh& target,
                                       const Eigen::MatrixXd& values) {
  if (values.rows() != target.num_vertices())
    throw AlgorithmError("transfer_vertex_values: " + std::to_string(values.rows()) +
                         " value rows for a target with " + std::to_string(target.num_vertices()) +
                         " vertices");
  Eigen::MatrixXd out(map.size(), values.cols());
  for (int i = 0; i < map.size(); ++i) {
    const int f = map.target_face[static_cast<size_t>(i)];
    if (f < 0) {
      out.row(i).setConstant(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    if (f >= target.num_faces())
      throw AlgorithmError("transfer_vertex_values: target face " + std::to_string(f) +
                           " out of range");
    const Vector3d& b = map.bary[static_cast<size_t>(i)];
    out.row(i) = b[0] * values.row(target.F(f, 0)) + b[1] * values.row(target.F(f, 1)) +
                 b[2] * values.row(target.F(f, 2));
  }
  return out;
}

Eigen::MatrixXd extend_to_repaired(const Eigen::MatrixXd& values, const Mesh& mesh,
                                   int file_vertices, const std::string& path) {
  const int nv = mesh.num_vertices();
  const int n = static_cast<int>(values.rows());
  if (n == nv) return values;
  if (n != file_vertices || n > nv)
    throw InvalidInputError(path, "has " + std::to_string(n) + " rows, the mesh has " +
                                      std::to_string(nv) + " vertices");
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(nv, values.cols());
  out.topRows(n) = values;
  std::vector<int> count(static_cast<size_t>(nv), 0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int j = 0; j < 3; ++j) {
      const int v = mesh.F(f, j);
      if (v < n) continue;
      for (int k = 0; k < 3; ++k) {
        const int u = mesh.F(f, k);
        if (u >= n) continue;
        out.row(v) += values.row(u);
        ++count[static_cast<size_t>(v)];
      }
    }
  for (int v = n; v < nv; ++v) {
    if (count[static_cast<size_t>(v)] > 0)
      out.row(v) /= count[static_cast<size_t>(v)];
    else
      out.row(v).setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  return out;
}

Eigen::MatrixXd parse_value_table(const std::string& text, const std::string& path) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  size_t cols = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const std::vector<std::string> t = tokens(line);
    if (t.empty()) continue;
    if (cols == 0) cols = t.size();
    if (t.size() != cols)
      throw InvalidInputError(path, "line " + std::to_string(lineno) + ": " +
                                        std::to_string(t.size()) + " values, earlier lines have " +
                                        std::to_string(cols));
    std::vector<double> r(cols);
    for (size_t k = 0; k < cols; ++k)
      if (!parse_double(t[k], &r[k]))
        throw InvalidInputError(
            path, "line " + std::to_string(lineno) + ": \"" + t[k] + "\" is not a number");
    rows.push_back(std::move(r));
  }
  if (rows.empty()) throw InvalidInputError(path, "no values");
  Eigen::MatrixXd M(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cols));
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t k = 0; k < cols; ++k)
      M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = rows[i][k];
  return M;
}

std::string format_value_table(const Eigen::MatrixXd& values) {
  std::string s;
  for (Eigen::Index i = 0; i < values.rows(); ++i) {
    for (Eigen::Index k = 0; k < values.cols(); ++k) s += (k ? " " : "") + fmt(values(i, k), 17);
    s += "\n";
  }
  return s;
}

std::vector<Landmark> parse_landmarks(const std::string& text, const std::string& path,
                                      const Mesh& mesh) {
  std::vector<Landmark> out;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const std::vector<std::string> t = tokens(line);
    if (t.empty()) continue;
    const std::string where = "line " + std::to_string(lineno) + ": ";
    Landmark l;
    long id = 0;
    if (t.size() == 1 && parse_int(t[0], &id)) {
      if (id < 0 || id >= mesh.num_vertices())
        throw InvalidInputError(path, where + "vertex id " + t[0] + " out of range (the mesh has " +
                                          std::to_string(mesh.num_vertices()) + " vertices)");
      l.vertex = static_cast<int>(id);
      l.point = mesh.V.row(l.vertex).transpose();
    } else if (t.size() == 3) {
      for (int k = 0; k < 3; ++k) {
        double v = 0;
        if (!parse_double(t[static_cast<size_t>(k)], &v) || !std::isfinite(v))
          throw InvalidInputError(
              path, where + "\"" + t[static_cast<size_t>(k)] + "\" is not a finite number");
        l.point[k] = v;
      }
    } else {
      throw InvalidInputError(path, where + "expected a vertex id or three coordinates");
    }
    out.push_back(l);
  }
  if (out.empty()) throw InvalidInputError(path, "no landmarks");
  return out;
}

std::vector<SourceLandmark> nearest_source_vertices(const SurfaceMap& map,
                                                    const std::vector<Landmark>& targets) {
  std::vector<SourceLandmark> out;
  for (const Landmark& l : targets) {
    SourceLandmark best;
    double d2 = std::numeric_limits<double>::infinity();
    for (int i = 0; i < map.size(); ++i) {
      if (map.target_face[static_cast<size_t>(i)] < 0) continue;
      const double d = (map.position[static_cast<size_t>(i)] - l.point).squaredNorm();
      if (d < d2) {
        d2 = d;
        best.source_vertex = i;
        best.image = map.position[static_cast<size_t>(i)];
      }
    }
    if (best.source_vertex < 0)
      throw AlgorithmError("nearest_source_vertices: no source vertex has an image");
    best.distance = std::sqrt(d2);
    out.push_back(best);
  }
  return out;
}

std::vector<TargetLandmark> source_landmark_images(const SurfaceMap& map, const Mesh& source,
                                                   const Mesh& target,
                                                   const std::vector<Landmark>& sources) {
  std::vector<TargetLandmark> out;
  for (const Landmark& l : sources) {
    TargetLandmark r;
    r.source_vertex = l.vertex;
    if (r.source_vertex < 0) {
      double d2 = std::numeric_limits<double>::infinity();
      for (int i = 0; i < source.num_vertices(); ++i) {
        const double d = (source.V.row(i).transpose() - l.point).squaredNorm();
        if (d < d2) {
          d2 = d;
          r.source_vertex = i;
        }
      }
    }
    if (r.source_vertex < 0 || r.source_vertex >= map.size())
      throw AlgorithmError("source_landmark_images: landmark vertex out of the map's range");
    const size_t i = static_cast<size_t>(r.source_vertex);
    r.target_face = map.target_face[i];
    if (r.target_face >= 0) {
      r.bary = map.bary[i];
      r.position = map.position[i];
      double d2 = std::numeric_limits<double>::infinity();
      for (int c = 0; c < 3; ++c) {
        const int v = target.F(r.target_face, c);
        const double d = (target.V.row(v).transpose() - r.position).squaredNorm();
        if (d < d2) {
          d2 = d;
          r.nearest_target_vertex = v;
        }
      }
    }
    out.push_back(r);
  }
  return out;
}

std::string format_source_landmarks(const std::vector<SourceLandmark>& l, const Mesh& source) {
  std::string s = "# source_vertex x y z image_distance\n";
  for (const auto& r : l) {
    const Vector3d p = source.V.row(r.source_vertex).transpose();
    s += std::to_string(r.source_vertex) + " " + fmt(p.x(), 9) + " " + fmt(p.y(), 9) + " " +
         fmt(p.z(), 9) + " " + fmt(r.distance, 9) + "\n";
  }
  return s;
}

std::string format_target_landmarks(const std::vector<TargetLandmark>& l) {
  std::string s = "# source_vertex target_face b0 b1 b2 x y z nearest_target_vertex\n";
  for (const auto& r : l) {
    s += std::to_string(r.source_vertex) + " " + std::to_string(r.target_face);
    for (int k = 0; k < 3; ++k) s += " " + fmt(r.bary[k], 12);
    for (int k = 0; k < 3; ++k) s += " " + fmt(r.position[k], 9);
    s += " " + std::to_string(r.nearest_target_vertex) + "\n";
  }
  return s;
}

}  // namespace xparam
