#include "common/mesh_io.h"

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "common/atomic_write.h"
#include "common/errors.h"

namespace xparam {
namespace {

using OpenMesh::Vec2f;
using OpenMesh::Vec3d;
using OpenMesh::Vec3f;
using OpenMesh::Vec3uc;
using OpenMesh::Vec4f;
using OpenMesh::Vec4uc;
using OpenMesh::IO::BaseImporter;
using VH = OpenMesh::VertexHandle;
using HH = OpenMesh::HalfedgeHandle;
using FH = OpenMesh::FaceHandle;
using EH = OpenMesh::EdgeHandle;

// Records what the reader sees, without building connectivity.
class SoupImporter : public BaseImporter {
 public:
  explicit SoupImporter(RawMesh& out) : out_(out) {}
  VH add_vertex(const Vec3f& p) override { return add_vertex(Vec3d(p[0], p[1], p[2])); }
  VH add_vertex(const Vec3d& p) override {
    out_.points.emplace_back(p[0], p[1], p[2]);
    return VH(static_cast<int>(out_.points.size()) - 1);
  }
  VH add_vertex() override { return add_vertex(Vec3d(0, 0, 0)); }
  HH add_edge(VH, VH) override { return HH(); }
  FH add_face(const VHandles& idx) override {
    std::vector<int> f;
    f.reserve(idx.size());
    for (auto v : idx) f.push_back(v.idx());
    out_.faces.push_back(std::move(f));
    return FH(static_cast<int>(out_.faces.size()) - 1);
  }
  FH add_face(HH) override { return FH(); }
  void add_face_texcoords(FH, VH, const std::vector<Vec2f>&) override {}
  void add_face_texcoords(FH, VH, const std::vector<Vec3f>&) override {}
  void set_face_texindex(FH, int) override {}
  void set_point(VH v, const Vec3f& p) override {
    if (v.idx() >= 0 && static_cast<size_t>(v.idx()) < out_.points.size())
      out_.points[static_cast<size_t>(v.idx())] = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  void set_halfedge(VH, HH) override {}
  void set_normal(VH, const Vec3f&) override {}
  void set_normal(VH, const Vec3d&) override {}
  void set_color(VH v, const Vec3uc& c) override {
    store_color(v, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
  }
  void set_color(VH v, const Vec4uc& c) override {
    store_color(v, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
  }
  void set_color(VH v, const Vec3f& c) override { store_color(v, c[0], c[1], c[2]); }
  void set_color(VH v, const Vec4f& c) override { store_color(v, c[0], c[1], c[2]); }
  void set_texcoord(VH, const Vec2f&) override {}
  void set_status(VH, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_next(HH, HH) override {}
  void set_face(HH, FH) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HH, const Vec2f&) override {}
  void set_texcoord(VH, const Vec3f&) override {}
  void set_texcoord(HH, const Vec3f&) override {}
  void set_status(HH, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_color(EH, const Vec3uc&) override {}
  void set_color(EH, const Vec4uc&) override {}
  void set_color(EH, const Vec3f&) override {}
  void set_color(EH, const Vec4f&) override {}
  void set_status(EH, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_normal(FH, const Vec3f&) override {}
  void set_normal(FH, const Vec3d&) override {}
  void set_color(FH, const Vec3uc&) override {}
  void set_color(FH, const Vec4uc&) override {}
  void set_color(FH, const Vec3f&) override {}
  void set_color(FH, const Vec4f&) override {}
  void set_status(FH, const OpenMesh::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}
  bool is_triangle_mesh() const override { return false; }
  size_t n_vertices() const override { return out_.points.size(); }
  size_t n_faces() const override { return out_.faces.size(); }
  size_t n_edges() const override { return 0; }

  /// Colours are kept only if every vertex got one.
  void finish_colors() {
    if (colored_ != out_.points.size() || out_.colors.size() != out_.points.size())
      out_.colors.clear();
  }

 private:
  void store_color(VH v, double r, double g, double b) {
    if (v.idx() < 0 || static_cast<size_t>(v.idx()) >= out_.points.size()) return;
    if (out_.colors.size() < out_.points.size())
      out_.colors.resize(out_.points.size(), Eigen::Vector3d::Zero());
    const size_t i = static_cast<size_t>(v.idx());
    out_.colors[i] =
        Eigen::Vector3d(std::clamp(r, 0.0, 1.0), std::clamp(g, 0.0, 1.0), std::clamp(b, 0.0, 1.0));
    if (has_color_.size() <= i) has_color_.resize(out_.points.size(), false);
    if (!has_color_[i]) ++colored_;
    has_color_[i] = true;
  }
  RawMesh& out_;
  std::vector<bool> has_color_;
  size_t colored_ = 0;  // vertices that got a colour
};

// Counts the elements the header of an OFF/PLY file announces, to detect truncation
// (OpenMesh's readers stop silently at EOF).
bool announced_counts(const std::string& path, const std::string& ext, long& nv, long& nf) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (ext == "off") {
    std::string header;
    while (std::getline(in, line)) {
      auto p = line.find('#');
      if (p != std::string::npos) line = line.substr(0, p);
      std::istringstream ls(line);
      std::string tok;
      while (ls >> tok) header += tok + " ";
      std::istringstream hs(header);
      std::string magic;
      hs >> magic;
      if (magic.size() < 3 || magic.substr(magic.size() - 3) != "OFF") return false;
      if (hs >> nv >> nf) return true;
    }
    return false;
  }
  if (ext == "ply") {
    nv = nf = -1;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::string a, b;
      long n;
      ls >> a;
      if (a == "element" && (ls >> b >> n)) {
        if (b == "vertex") nv = n;
        if (b == "face") nf = n;
      }
      if (a == "end_header") break;
    }
    return nv >= 0 && nf >= 0;
  }
  return false;
}


// Parses one number token; accepts nan/inf so that validation can name them.
bool parse_double(const std::string& tok, double& out) {
  if (tok.empty()) return false;
  char* end = nullptr;
  out = std::strtod(tok.c_str(), &end);
  return end && *end == '\0';
}

bool parse_int(const std::string& tok, long& out) {
  if (tok.empty()) return false;
  char* end = nullptr;
  out = std::strtol(tok.c_str(), &end, 10);
  return end && *end == '\0';
}

// Tokenizer over a text file that skips '#' comments and tracks line numbers.
class Tokens {
 public:
  explicit Tokens(const std::string& text) : in_(text) {}
  bool next(std::string& tok) {
    while (!(ls_ >> tok)) {
      std::string line;
      if (!std::getline(in_, line)) return false;
      ++line_;
      auto p = line.find('#');
      if (p != std::string::npos) line = line.substr(0, p);
      ls_.clear();
      ls_.str(line);
    }
    return true;
  }
  int line() const { return line_; }
  /// The next token on the current line only (false at the end of the line).
  bool next_on_line(std::string& tok) { return static_cast<bool>(ls_ >> tok); }
  /// Drops what is left of the current line (OFF faces may carry colours after the indices).
  void drop_rest_of_line() {
    ls_.clear();
    ls_.str("");
  }

 private:
  std::istringstream in_;
  std::istringstream ls_;
  int line_ = 0;
};

RawMesh read_off(const std::string& path, const std::string& text) {
  Tokens t(text);
  std::string tok;
  if (!t.next(tok)) throw InvalidInputError(path, "file is empty");
  const bool color = tok == "COFF" || tok == "CNOFF", normal = tok == "NOFF" || tok == "CNOFF";
  if (tok != "OFF" && !color && !normal) {
    if (tok.size() >= 3 && tok.substr(tok.size() - 3) == "OFF")
      throw InvalidInputError(path, "OFF variant \"" + tok + "\" is not supported");
    throw InvalidInputError(path, "not an OFF file (first token \"" + tok.substr(0, 20) + "\")");
  }
  long nv = 0, nf = 0, ne = 0;
  std::string a, b, c;
  if (!t.next(a) || !t.next(b) || !t.next(c) || !parse_int(a, nv) || !parse_int(b, nf) ||
      !parse_int(c, ne) || nv < 0 || nf < 0)
    throw InvalidInputError(path, "malformed OFF header (expected vertex, face and edge counts)");
  RawMesh raw;
  raw.points.reserve(static_cast<size_t>(nv));
  bool colors_ok = color, decimal_colors = false;
  for (long i = 0; i < nv; ++i) {
    double xyz[3];
    for (int k = 0; k < 3; ++k) {
      if (!t.next(tok))
        throw InvalidInputError(path, "truncated: header announces " + std::to_string(nv) +
                                          " vertices and " + std::to_string(nf) +
                                          " faces, file ends in vertex " + std::to_string(i));
      if (!parse_double(tok, xyz[k]))
        throw InvalidInputError(path, "line " + std::to_string(t.line()) + ": bad coordinate \"" +
                                          tok.substr(0, 20) + "\"");
    }
    if (color && colors_ok) {  // [normal] then colour follow on the same line (CNOFF, COFF)
      std::string skip;
      for (int k = 0; k < (normal ? 3 : 0) && colors_ok; ++k) colors_ok = t.next_on_line(skip);
      Eigen::Vector3d rgb;
      for (int k = 0; k < 3 && colors_ok; ++k) {
        colors_ok = t.next_on_line(tok) && parse_double(tok, rgb[k]) && std::isfinite(rgb[k]);
        if (colors_ok && tok.find_first_of(".eE") != std::string::npos) decimal_colors = true;
      }
      if (colors_ok) raw.colors.push_back(rgb);
    }
    t.drop_rest_of_line();  // alpha / normals / anything else on the vertex line
    raw.points.emplace_back(xyz[0], xyz[1], xyz[2]);
  }
  // Colours only when every vertex has one: integers are 0..255, decimals 0..1.
  if (!colors_ok || raw.colors.size() != raw.points.size()) {
    raw.colors.clear();
  } else {
    for (auto& c : raw.colors)
      for (int k = 0; k < 3; ++k) c[k] = std::clamp(decimal_colors ? c[k] : c[k] / 255.0, 0.0, 1.0);
  }
  raw.faces.reserve(static_cast<size_t>(nf));
  for (long f = 0; f < nf; ++f) {
    long n = 0;
    if (!t.next(tok))
      throw InvalidInputError(path, "truncated: header announces " + std::to_string(nf) +
                                        " faces, file ends after " + std::to_string(f));
    if (!parse_int(tok, n) || n < 0 || n > 1000)
      throw InvalidInputError(path, "line " + std::to_string(t.line()) + ": bad face size \"" +
                                        tok.substr(0, 20) + "\"");
    std::vector<int> face;
    const int line = t.line();
    for (long k = 0; k < n; ++k) {
      long v = 0;
      if (!t.next(tok))
        throw InvalidInputError(path, "truncated: file ends inside face " + std::to_string(f));
      if (!parse_int(tok, v))
        throw InvalidInputError(path, "line " + std::to_string(t.line()) + ": bad vertex index \"" +
                                          tok.substr(0, 20) + "\"");
      face.push_back(static_cast<int>(v));
    }
    (void)line;
    t.drop_rest_of_line();
    raw.faces.push_back(std::move(face));
  }
  return raw;
}

RawMesh read_obj(const std::string& path, const std::string& text) {
  RawMesh raw;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    auto p = line.find('#');
    if (p != std::string::npos) line = line.substr(0, p);
    std::istringstream ls(line);
    std::string kw;
    if (!(ls >> kw)) continue;
    if (kw == "v") {
      double xyz[3];
      std::string tok;
      for (int k = 0; k < 3; ++k)
        if (!(ls >> tok) || !parse_double(tok, xyz[k]))
          throw InvalidInputError(path, "line " + std::to_string(lineno) +
                                            ": vertex needs three numeric coordinates");
      raw.points.emplace_back(xyz[0], xyz[1], xyz[2]);
    } else if (kw == "f") {
      std::vector<int> face;
      std::string tok;
      while (ls >> tok) {
        long v = 0;
        std::string head = tok.substr(0, tok.find('/'));
        if (!parse_int(head, v) || v == 0)
          throw InvalidInputError(path, "line " + std::to_string(lineno) + ": bad face index \"" +
                                            tok.substr(0, 20) + "\"");
        // 1-based; negative indices count back from the latest vertex.
        long idx = v > 0 ? v - 1 : static_cast<long>(raw.points.size()) + v;
        face.push_back(static_cast<int>(idx));
      }
      raw.faces.push_back(std::move(face));
    }
  }
  return raw;
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

std::string file_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext = ext.substr(1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

RawMesh read_mesh_raw(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InvalidInputError(path, "file does not exist");
  if (std::filesystem::is_directory(path, ec)) throw InvalidInputError(path, "is a directory");
  const std::string ext = file_extension(path);
  if (ext != "off" && ext != "obj" && ext != "ply" && ext != "stl")
    throw InvalidInputError(path, "unsupported mesh format \"." + ext +
                                      "\" (supported: .off .obj .ply .stl)");
  auto size = std::filesystem::file_size(path, ec);
  if (ec || size == 0) throw InvalidInputError(path, "file is empty");

  RawMesh raw;
  if (ext == "off" || ext == "obj") {
    const std::string text = read_file(path);
    raw = ext == "off" ? read_off(path, text) : read_obj(path, text);
    if (raw.points.empty()) throw InvalidInputError(path, "contains no vertices");
    if (raw.faces.empty()) throw InvalidInputError(path, "contains no faces");
    return raw;
  }
  SoupImporter importer(raw);
  OpenMesh::IO::Options opt;
  // Without this request OpenMesh's PLY reader skips the colour properties. It delivers them
  // as 8-bit values (float colours truncated to 1/255 steps).
  if (ext == "ply") opt += OpenMesh::IO::Options::VertexColor;
  // OpenMesh's readers print diagnostics to std::cerr; silence them, we report ourselves.
  std::streambuf* old = std::cerr.rdbuf();
  std::ostringstream sink;
  std::cerr.rdbuf(sink.rdbuf());
  bool ok = false;
  try {
    ok = OpenMesh::IO::IOManager().read(path, importer, opt);
  } catch (...) {
    ok = false;
  }
  std::cerr.rdbuf(old);
  if (!ok) throw InvalidInputError(path, "could not parse as ." + ext + " (malformed or truncated)");
  importer.finish_colors();
  long nv = 0, nf = 0;
  if (announced_counts(path, ext, nv, nf)) {
    if (static_cast<long>(raw.points.size()) < nv || static_cast<long>(raw.faces.size()) < nf)
      throw InvalidInputError(path, "truncated: header announces " + std::to_string(nv) +
                                        " vertices and " + std::to_string(nf) + " faces, read " +
                                        std::to_string(raw.points.size()) + " and " +
                                        std::to_string(raw.faces.size()));
  }
  if (raw.points.empty()) throw InvalidInputError(path, "contains no vertices");
  if (raw.faces.empty()) throw InvalidInputError(path, "contains no faces");
  return raw;
}

void write_mesh(const std::string& path, const Mesh& mesh, const MeshWriteOptions& options) {
  const std::string ext = file_extension(path);
  const bool colors = options.vertex_colors.rows() == mesh.V.rows() && mesh.V.rows() > 0;
  auto col = [&](int i, int k) {
    double c = std::clamp(options.vertex_colors(i, k), 0.0, 1.0);
    return static_cast<int>(std::lround(c * 255.0));
  };
  std::string out;
  if (ext == "off") {
    std::ostringstream os;
    os << (colors ? "COFF\n" : "OFF\n") << mesh.V.rows() << " " << mesh.F.rows() << " 0\n";
    for (int i = 0; i < mesh.V.rows(); ++i) {
      os << fmt(mesh.V(i, 0)) << " " << fmt(mesh.V(i, 1)) << " " << fmt(mesh.V(i, 2));
      if (colors) os << " " << col(i, 0) << " " << col(i, 1) << " " << col(i, 2) << " 255";
      os << "\n";
    }
    for (int f = 0; f < mesh.F.rows(); ++f)
      os << "3 " << mesh.F(f, 0) << " " << mesh.F(f, 1) << " " << mesh.F(f, 2) << "\n";
    out = os.str();
  } else if (ext == "obj") {
    std::ostringstream os;
    for (int i = 0; i < mesh.V.rows(); ++i)
      os << "v " << fmt(mesh.V(i, 0)) << " " << fmt(mesh.V(i, 1)) << " " << fmt(mesh.V(i, 2))
         << "\n";
    for (int f = 0; f < mesh.F.rows(); ++f)
      os << "f " << mesh.F(f, 0) + 1 << " " << mesh.F(f, 1) + 1 << " " << mesh.F(f, 2) + 1 << "\n";
    out = os.str();
  } else if (ext == "ply") {
    std::ostringstream os;
    os << "ply\nformat " << (options.binary ? "binary_little_endian" : "ascii") << " 1.0\n"
       << "comment written by xparam\n"
       << "element vertex " << mesh.V.rows() << "\n"
       << "property double x\nproperty double y\nproperty double z\n";
    if (colors) os << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    os << "element face " << mesh.F.rows() << "\nproperty list uchar int vertex_indices\n";
    if (options.edges.rows() > 0)
      os << "element edge " << options.edges.rows() << "\nproperty int vertex1\nproperty int vertex2\n";
    os << "end_header\n";
    if (!options.binary) {
      for (int i = 0; i < mesh.V.rows(); ++i) {
        os << fmt(mesh.V(i, 0)) << " " << fmt(mesh.V(i, 1)) << " " << fmt(mesh.V(i, 2));
        if (colors) os << " " << col(i, 0) << " " << col(i, 1) << " " << col(i, 2);
        os << "\n";
      }
      for (int f = 0; f < mesh.F.rows(); ++f)
        os << "3 " << mesh.F(f, 0) << " " << mesh.F(f, 1) << " " << mesh.F(f, 2) << "\n";
      for (int e = 0; e < options.edges.rows(); ++e)
        os << options.edges(e, 0) << " " << options.edges(e, 1) << "\n";
      out = os.str();
    } else {
      out = os.str();
      auto put = [&](const void* p, size_t n) { out.append(static_cast<const char*>(p), n); };
      for (int i = 0; i < mesh.V.rows(); ++i) {
        for (int k = 0; k < 3; ++k) {
          double d = mesh.V(i, k);
          put(&d, 8);
        }
        if (colors)
          for (int k = 0; k < 3; ++k) {
            unsigned char c = static_cast<unsigned char>(col(i, k));
            put(&c, 1);
          }
      }
      for (int f = 0; f < mesh.F.rows(); ++f) {
        unsigned char n = 3;
        put(&n, 1);
        for (int k = 0; k < 3; ++k) {
          int idx = mesh.F(f, k);
          put(&idx, 4);
        }
      }
      for (int e = 0; e < options.edges.rows(); ++e)
        for (int k = 0; k < 2; ++k) {
          int idx = options.edges(e, k);
          put(&idx, 4);
        }
    }
  } else if (ext == "stl") {
    std::ostringstream os;
    os << "solid xparam\n";
    for (int f = 0; f < mesh.F.rows(); ++f) {
      Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                      c = mesh.V.row(mesh.F(f, 2));
      Eigen::Vector3d n = (b - a).cross(c - a);
      if (n.norm() > 0) n.normalize();
      os << "facet normal " << fmt(n.x()) << " " << fmt(n.y()) << " " << fmt(n.z())
         << "\nouter loop\n";
      for (const auto& p : {a, b, c})
        os << "vertex " << fmt(p.x()) << " " << fmt(p.y()) << " " << fmt(p.z()) << "\n";
      os << "endloop\nendfacet\n";
    }
    os << "endsolid xparam\n";
    out = os.str();
  } else {
    throw std::runtime_error(path + ": unsupported output mesh format \"." + ext + "\"");
  }
  write_file_atomic(path, out);
}

void write_ply_graph(const std::string& path, const Eigen::MatrixXd& points,
                     const Eigen::MatrixXi& edges, const Eigen::MatrixXd& vertex_colors) {
  Mesh m;
  m.V = points;
  m.F.resize(0, 3);
  MeshWriteOptions o;
  o.edges = edges;
  o.vertex_colors = vertex_colors;
  write_mesh(path, m, o);
}

}  // namespace xparam
