#include "common/mesh_io.h"

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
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

// A token or header word quoted for a one-line message: at most 20 characters, anything but
// printable ASCII shown as '?' (file contents must not break the message over lines).
std::string quote(const std::string& s) {
  std::string q = "\"";
  for (size_t i = 0; i < s.size() && i < 20; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    q += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > 20) q += "...";
  return q + "\"";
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
  errno = 0;
  out = std::strtol(tok.c_str(), &end, 10);
  return end && *end == '\0' && errno != ERANGE;
}

// A vertex index as read (long) fits an int; the range against the vertex count is checked by
// validate_and_repair.
bool fits_int(long v) {
  return v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max();
}

// Tokenizer over a text file that skips '#' comments and tracks line numbers. Tokens are runs
// of characters other than the C locale's white space (" \t\n\v\f\r"), lines end at '\n'
// (a last line without one counts). A pointer scan over the text: the stream-based version it
// replaced spent 30-50 ms on the 1.3 MB tosca horse, most of a stage's mesh loading.
class Tokens {
 public:
  explicit Tokens(const std::string& text) : text_(text) {}
  bool next(std::string& tok) {
    while (!next_on_line(tok))
      if (!next_line()) return false;
    return true;
  }
  /// Moves to the start of the next line (false at the end of the text).
  bool next_line() {
    if (next_ >= text_.size()) return false;
    const size_t start = next_;
    size_t end = text_.find('\n', start);
    if (end == std::string::npos) end = text_.size();
    next_ = end + 1;
    ++line_;
    cur_ = start;
    const void* hash = std::memchr(text_.data() + start, '#', end - start);
    content_end_ = hash ? static_cast<size_t>(static_cast<const char*>(hash) - text_.data()) : end;
    return true;
  }
  int line() const { return line_; }
  /// The next token on the current line only (false at the end of the line).
  bool next_on_line(std::string& tok) {
    while (cur_ < content_end_ && is_space(text_[cur_])) ++cur_;
    if (cur_ >= content_end_) return false;
    const size_t start = cur_;
    while (cur_ < content_end_ && !is_space(text_[cur_])) ++cur_;
    tok.assign(text_, start, cur_ - start);
    return true;
  }
  /// Drops what is left of the current line (OFF faces may carry colours after the indices).
  void drop_rest_of_line() { cur_ = content_end_; }

 private:
  static bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r';
  }
  const std::string& text_;
  size_t next_ = 0;         ///< start of the line after the current one
  size_t cur_ = 0;          ///< scan position in the current line
  size_t content_end_ = 0;  ///< end of the current line's text before any '#'
  int line_ = 0;
};

RawMesh read_off(const std::string& path, const std::string& text) {
  Tokens t(text);
  std::string tok;
  if (!t.next(tok)) throw InvalidInputError(path, "file is empty");
  const bool color = tok == "COFF" || tok == "CNOFF", normal = tok == "NOFF" || tok == "CNOFF";
  if (tok != "OFF" && !color && !normal) {
    if (tok.size() >= 3 && tok.substr(tok.size() - 3) == "OFF")
      throw InvalidInputError(path, "OFF variant " + quote(tok) + " is not supported");
    throw InvalidInputError(path, "not an OFF file (first token " + quote(tok) + ")");
  }
  long nv = 0, nf = 0, ne = 0;
  std::string a, b, c;
  if (!t.next(a) || !t.next(b) || !t.next(c) || !parse_int(a, nv) || !parse_int(b, nf) ||
      !parse_int(c, ne) || nv < 0 || nf < 0)
    throw InvalidInputError(path, "malformed OFF header (expected vertex, face and edge counts)");
  // Every count is checked against what the file can hold before anything is reserved: a vertex
  // takes at least 6 bytes of text ("0 0 0\n"), a face at least 2 ("0\n"). Valid files always
  // pass (they also hold the header).
  const unsigned long size = text.size(), unv = static_cast<unsigned long>(nv),
                      unf = static_cast<unsigned long>(nf);
  if (unv > size / 6 || nv > std::numeric_limits<int>::max())
    throw InvalidInputError(path, "header announces " + std::to_string(nv) +
                                      " vertices but the file is only " + std::to_string(size) +
                                      " bytes (a vertex takes at least 6)");
  if (unf > size / 2 || nf > std::numeric_limits<int>::max())
    throw InvalidInputError(path, "header announces " + std::to_string(nf) +
                                      " faces but the file is only " + std::to_string(size) +
                                      " bytes (a face takes at least 2)");
  if (6 * unv + 2 * unf > size)
    throw InvalidInputError(path, "header announces " + std::to_string(nv) + " vertices and " +
                                      std::to_string(nf) + " faces but the file is only " +
                                      std::to_string(size) + " bytes");
  RawMesh raw;
  raw.points.reserve(unv);
  bool colors_ok = color, decimal_colors = false;
  for (long i = 0; i < nv; ++i) {
    double xyz[3];
    for (int k = 0; k < 3; ++k) {
      if (!t.next(tok))
        throw InvalidInputError(path, "truncated: header announces " + std::to_string(nv) +
                                          " vertices and " + std::to_string(nf) +
                                          " faces, file ends in vertex " + std::to_string(i));
      if (!parse_double(tok, xyz[k]))
        throw InvalidInputError(
            path, "line " + std::to_string(t.line()) + ": bad coordinate " + quote(tok));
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
  raw.faces.reserve(unf);
  for (long f = 0; f < nf; ++f) {
    long n = 0;
    if (!t.next(tok))
      throw InvalidInputError(path, "truncated: header announces " + std::to_string(nf) +
                                        " faces, file ends after " + std::to_string(f));
    if (!parse_int(tok, n) || n < 0 || n > 1000)
      throw InvalidInputError(path,
                              "line " + std::to_string(t.line()) + ": bad face size " + quote(tok));
    std::vector<int> face;
    const int line = t.line();
    for (long k = 0; k < n; ++k) {
      long v = 0;
      if (!t.next(tok))
        throw InvalidInputError(path, "truncated: file ends inside face " + std::to_string(f));
      if (!parse_int(tok, v) || !fits_int(v))
        throw InvalidInputError(
            path, "line " + std::to_string(t.line()) + ": bad vertex index " + quote(tok));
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
  Tokens t(text);
  std::string kw, tok;
  while (t.next_line()) {
    const int lineno = t.line();
    if (!t.next_on_line(kw)) continue;
    if (kw == "v") {
      double xyz[3];
      for (int k = 0; k < 3; ++k)
        if (!t.next_on_line(tok) || !parse_double(tok, xyz[k]))
          throw InvalidInputError(path, "line " + std::to_string(lineno) +
                                            ": vertex needs three numeric coordinates");
      raw.points.emplace_back(xyz[0], xyz[1], xyz[2]);
    } else if (kw == "f") {
      std::vector<int> face;
      while (t.next_on_line(tok)) {
        long v = 0;
        std::string head = tok.substr(0, tok.find('/'));
        if (!parse_int(head, v) || v == 0 || !fits_int(v))
          throw InvalidInputError(
              path, "line " + std::to_string(lineno) + ": bad face index " + quote(tok));
        // 1-based; negative indices count back from the latest vertex.
        // (An index before the first vertex stays negative; validation names it.)
        long idx = v > 0 ? v - 1 : static_cast<long>(raw.points.size()) + v;
        if (!fits_int(idx))
          throw InvalidInputError(path, "line " + std::to_string(lineno) + ": face index " +
                                            quote(tok) + " is out of range");
        face.push_back(static_cast<int>(idx));
      }
      raw.faces.push_back(std::move(face));
    }
  }
  return raw;
}

// --- PLY ------------------------------------------------------------------------------------
// Our own reader for what a triangle mesh needs (OpenMesh's crashes or loops forever on some
// malformed headers): the header is validated completely (keywords, types, element counts
// against the file size) before anything is allocated, and every read is bounds-checked.
// Supported: ascii, binary_little_endian and binary_big_endian 1.0; any elements and
// properties (unknown ones are skipped); vertex x y z [red green blue] and face
// vertex_indices (or vertex_index) are used.

enum class PlyType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

bool ply_type_from_name(const std::string& s, PlyType& t) {
  static const std::pair<const char*, PlyType> kNames[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUInt8},
      {"uint8", PlyType::kUInt8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUInt16},  {"uint16", PlyType::kUInt16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUInt32},     {"uint32", PlyType::kUInt32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [name, type] : kNames)
    if (s == name) {
      t = type;
      return true;
    }
  return false;
}

size_t ply_type_size(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUInt8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUInt16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUInt32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 8;
}

bool ply_type_is_integer(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

// The largest value of an integer type (list counts are checked against it).
double ply_type_max(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
      return 127;
    case PlyType::kUInt8:
      return 255;
    case PlyType::kInt16:
      return 32767;
    case PlyType::kUInt16:
      return 65535;
    case PlyType::kInt32:
      return 2147483647.0;
    case PlyType::kUInt32:
      return 4294967295.0;
    case PlyType::kFloat32:
    case PlyType::kFloat64:
      break;
  }
  return std::numeric_limits<double>::max();
}

struct PlyProperty {
  std::string name;
  bool list = false;
  PlyType count_type = PlyType::kUInt8;  ///< lists only
  PlyType type = PlyType::kFloat32;      ///< the value (lists: each item)
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
  int find(const std::string& prop) const {
    for (size_t i = 0; i < properties.size(); ++i)
      if (properties[i].name == prop) return static_cast<int>(i);
    return -1;
  }
  /// "vertices", "faces" or "<name> elements", for messages.
  std::string plural() const {
    if (name == "vertex") return "vertices";
    if (name == "face") return "faces";
    return quote(name) + " elements";
  }
};

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t data_offset = 0;  ///< first byte after the end_header line
};

// A non-negative decimal integer, digits only.
bool parse_count(const std::string& tok, uint64_t& out) {
  if (tok.empty() || tok.size() > 19) return false;
  out = 0;
  for (char c : tok) {
    if (c < '0' || c > '9') return false;
    out = out * 10 + static_cast<uint64_t>(c - '0');
  }
  return true;
}

PlyHeader parse_ply_header(const std::string& path, const std::string& text) {
  auto bad = [&](int line, const std::string& what) {
    return InvalidInputError(path,
                             "malformed PLY header: line " + std::to_string(line) + ": " + what);
  };
  PlyHeader h;
  bool have_format = false, ended = false;
  size_t pos = 0;
  int line_no = 0;
  while (pos < text.size() && !ended) {
    const size_t eol = text.find('\n', pos);
    const size_t len = (eol == std::string::npos ? text.size() : eol) - pos;
    std::istringstream ls(text.substr(pos, len));
    pos = eol == std::string::npos ? text.size() : eol + 1;
    ++line_no;
    std::string kw;
    std::vector<std::string> w;
    const bool blank = !(ls >> kw);
    if (line_no == 1) {
      std::string extra;
      if (blank || kw != "ply" || (ls >> extra))
        throw InvalidInputError(path,
                                "could not parse as .ply: not a PLY file (the first line "
                                "is not \"ply\")");
      continue;
    }
    if (blank || kw == "comment" || kw == "obj_info") continue;
    for (std::string x; ls >> x;) w.push_back(x);
    if (kw == "end_header") {
      ended = true;
    } else if (kw == "format") {
      if (have_format) throw bad(line_no, "a second format line");
      if (w.size() != 2)
        throw bad(line_no, "expected \"format ascii|binary_little_endian|binary_big_endian 1.0\"");
      if (w[0] == "ascii")
        h.format = PlyFormat::kAscii;
      else if (w[0] == "binary_little_endian")
        h.format = PlyFormat::kBinaryLittleEndian;
      else if (w[0] == "binary_big_endian")
        h.format = PlyFormat::kBinaryBigEndian;
      else
        throw bad(line_no, "unknown format " + quote(w[0]));
      if (w[1] != "1.0" && w[1] != "1") throw bad(line_no, "unsupported version " + quote(w[1]));
      have_format = true;
    } else if (kw == "element") {
      if (w.size() != 2) throw bad(line_no, "expected \"element <name> <count>\"");
      PlyElement e;
      e.name = w[0];
      if (!parse_count(w[1], e.count))
        throw bad(line_no, "element " + quote(w[0]) + " has count " + quote(w[1]) +
                               ", not a non-negative integer");
      for (const auto& other : h.elements)
        if (other.name == e.name) throw bad(line_no, "element " + quote(e.name) + " twice");
      h.elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (h.elements.empty()) throw bad(line_no, "property before any element line");
      PlyProperty p;
      if (!w.empty() && w[0] == "list") {
        if (w.size() != 4)
          throw bad(line_no, "expected \"property list <count type> <type> <name>\"");
        if (!ply_type_from_name(w[1], p.count_type) || !ply_type_is_integer(p.count_type))
          throw bad(line_no, "list count type " + quote(w[1]) + " is not an integer type");
        if (!ply_type_from_name(w[2], p.type))
          throw bad(line_no, "unknown property type " + quote(w[2]));
        p.list = true;
        p.name = w[3];
      } else {
        if (w.size() != 2) throw bad(line_no, "expected \"property <type> <name>\"");
        if (!ply_type_from_name(w[0], p.type))
          throw bad(line_no, "unknown property type " + quote(w[0]));
        p.name = w[1];
      }
      PlyElement& e = h.elements.back();
      if (e.find(p.name) >= 0)
        throw bad(line_no,
                  "element " + quote(e.name) + " has property " + quote(p.name) + " twice");
      e.properties.push_back(std::move(p));
    } else {
      throw bad(line_no, "unknown keyword " + quote(kw));
    }
  }
  if (!ended)
    throw InvalidInputError(path, "malformed PLY header: no end_header line (truncated?)");
  if (!have_format) throw InvalidInputError(path, "malformed PLY header: no format line");
  h.data_offset = pos;
  return h;
}

// Sequential, bounds-checked access to the data after the header.
class PlyData {
 public:
  enum Status { kOk, kEnd, kBadNumber };
  PlyData(const std::string& text, size_t offset, PlyFormat format)
      : text_(text), pos_(offset), format_(format) {}
  size_t remaining() const { return text_.size() - pos_; }
  /// Reads one value of type `t` as a double (exact for every integer type).
  Status read(PlyType t, double& v, std::string& token) {
    if (format_ == PlyFormat::kAscii) {
      while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
      if (pos_ == text_.size()) return kEnd;
      const size_t start = pos_;
      while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
      token.assign(text_, start, pos_ - start);
      return parse_double(token, v) ? kOk : kBadNumber;
    }
    const size_t n = ply_type_size(t);
    if (remaining() < n) return kEnd;
    unsigned char b[8];
    std::memcpy(b, text_.data() + pos_, n);
    pos_ += n;
    const bool little_host = [] {
      const uint16_t one = 1;
      unsigned char c;
      std::memcpy(&c, &one, 1);
      return c == 1;
    }();
    if ((format_ == PlyFormat::kBinaryLittleEndian) != little_host) std::reverse(b, b + n);
    switch (t) {
      case PlyType::kInt8:
        v = get<int8_t>(b);
        break;
      case PlyType::kUInt8:
        v = get<uint8_t>(b);
        break;
      case PlyType::kInt16:
        v = get<int16_t>(b);
        break;
      case PlyType::kUInt16:
        v = get<uint16_t>(b);
        break;
      case PlyType::kInt32:
        v = get<int32_t>(b);
        break;
      case PlyType::kUInt32:
        v = get<uint32_t>(b);
        break;
      case PlyType::kFloat32:
        v = static_cast<double>(get<float>(b));
        break;
      case PlyType::kFloat64:
        v = get<double>(b);
        break;
    }
    return kOk;
  }

 private:
  template <typename T>
  static double get(const unsigned char* b) {
    T x;
    std::memcpy(&x, b, sizeof x);
    return static_cast<double>(x);
  }
  const std::string& text_;
  size_t pos_;
  PlyFormat format_;
};

RawMesh read_ply(const std::string& path, const std::string& text) {
  const PlyHeader h = parse_ply_header(path, text);
  const bool ascii = h.format == PlyFormat::kAscii;
  const uint64_t data_bytes = text.size() - h.data_offset;

  // What the file can hold: each element instance takes at least its scalar sizes and list
  // counts (binary) or one number and a separator per property (ASCII; the last separator may
  // be missing). Checked before anything is allocated.
  uint64_t needed = 0;
  for (const auto& e : h.elements) {
    if (e.properties.empty() || e.count == 0) continue;  // takes no bytes
    uint64_t per = 0;
    for (const auto& p : e.properties)
      per += ascii ? 2 : ply_type_size(p.list ? p.count_type : p.type);
    const uint64_t room = data_bytes + (ascii ? 1 : 0);
    if (e.count > room / per || needed + e.count * per > room)
      throw InvalidInputError(path, "header announces " + std::to_string(e.count) + " " +
                                        e.plural() + " but the file is only " +
                                        std::to_string(text.size()) +
                                        " bytes (truncated or "
                                        "malformed; each needs at least " +
                                        std::to_string(per) + " bytes)");
    needed += e.count * per;
  }

  const PlyElement* vertex = nullptr;
  const PlyElement* face = nullptr;
  for (const auto& e : h.elements) {
    if (e.name == "vertex") vertex = &e;
    if (e.name == "face") face = &e;
  }
  if (!vertex || vertex->count == 0) throw InvalidInputError(path, "contains no vertices");
  int xyz[3], rgb[3];
  const char* kXyz[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    xyz[k] = vertex->find(kXyz[k]);
    if (xyz[k] < 0 || vertex->properties[static_cast<size_t>(xyz[k])].list)
      throw InvalidInputError(path,
                              std::string("PLY vertex element has no scalar property ") + kXyz[k]);
  }
  bool colors = true;
  const char* kRgb[3] = {"red", "green", "blue"};
  for (int k = 0; k < 3; ++k) {
    rgb[k] = vertex->find(kRgb[k]);
    if (rgb[k] < 0) rgb[k] = vertex->find(std::string("diffuse_") + kRgb[k]);
    if (rgb[k] < 0 || vertex->properties[static_cast<size_t>(rgb[k])].list) colors = false;
  }
  int indices = -1;
  if (face) {
    indices = face->find("vertex_indices");
    if (indices < 0) indices = face->find("vertex_index");
    if (indices < 0 || !face->properties[static_cast<size_t>(indices)].list)
      throw InvalidInputError(path, "PLY face element has no vertex_indices list");
  }
  constexpr uint64_t kMaxCount = static_cast<uint64_t>(std::numeric_limits<int>::max());
  if (vertex->count > kMaxCount || (face && face->count > kMaxCount))
    throw InvalidInputError(
        path, "more than " + std::to_string(kMaxCount) + " vertices or faces are not supported");

  RawMesh raw;
  raw.points.reserve(static_cast<size_t>(vertex->count));
  if (colors) raw.colors.reserve(static_cast<size_t>(vertex->count));
  if (face) raw.faces.reserve(static_cast<size_t>(face->count));
  PlyData in(text, h.data_offset, h.format);
  std::string token;
  for (const auto& e : h.elements) {
    const bool is_vertex = &e == vertex, is_face = &e == face;
    for (uint64_t i = 0; i < e.count && !e.properties.empty(); ++i) {
      auto value = [&](PlyType t) {
        double v = 0;
        switch (in.read(t, v, token)) {
          case PlyData::kOk:
            return v;
          case PlyData::kEnd:
            throw InvalidInputError(path, "truncated: header announces " + std::to_string(e.count) +
                                              " " + e.plural() + ", data ends in number " +
                                              std::to_string(i));
          case PlyData::kBadNumber:
            break;
        }
        throw InvalidInputError(path, "bad number " + quote(token) + " in " + e.plural() +
                                          " (number " + std::to_string(i) + ")");
      };
      Eigen::Vector3d p = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero();
      std::vector<int> f;
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& prop = e.properties[k];
        if (!prop.list) {
          const double v = value(prop.type);
          if (!is_vertex) continue;
          for (int a = 0; a < 3; ++a) {
            if (xyz[a] == static_cast<int>(k)) p[a] = v;
            if (colors && rgb[a] == static_cast<int>(k)) {
              // Integer colours are 0..255, floating-point ones 0..1.
              const double x = ply_type_is_integer(prop.type) ? v / 255.0 : v;
              c[a] = std::isfinite(x) ? std::clamp(x, 0.0, 1.0) : 0.0;
            }
          }
          continue;
        }
        const double n = value(prop.count_type);
        // Binary counts are integers of their type; ASCII ones could be anything.
        if (!(n >= 0) || n != std::floor(n) || n > ply_type_max(prop.count_type))
          throw InvalidInputError(path, "bad list length " +
                                            quote(ascii ? token : std::to_string(n)) + " in " +
                                            e.plural() + " (number " + std::to_string(i) + ")");
        const uint64_t len = static_cast<uint64_t>(n);
        const uint64_t item = ascii ? 2 : ply_type_size(prop.type);
        if (len > (in.remaining() + (ascii ? 1 : 0)) / item)
          throw InvalidInputError(path, "truncated: a list of " + std::to_string(len) +
                                            " values in " + e.plural() + " (number " +
                                            std::to_string(i) + ") runs past the end of the file");
        const bool keep = is_face && indices == static_cast<int>(k);
        if (keep) f.reserve(static_cast<size_t>(len));
        for (uint64_t j = 0; j < len; ++j) {
          const double v = value(prop.type);
          if (!keep) continue;
          if (!(v == std::floor(v)) || v < std::numeric_limits<int>::min() ||
              v > std::numeric_limits<int>::max())
            throw InvalidInputError(path, "face " + std::to_string(i) + ": bad vertex index " +
                                              (ascii ? quote(token) : std::to_string(v)));
          f.push_back(static_cast<int>(v));
        }
      }
      if (is_vertex) {
        raw.points.push_back(p);
        if (colors) raw.colors.push_back(c);
      }
      if (is_face) raw.faces.push_back(std::move(f));
    }
  }
  return raw;
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Text output appended to a string: numbers by std::to_chars, which prints exactly what printf's
// "%.17g" (doubles) and "%d" print, without the stream machinery.
class TextOut {
 public:
  explicit TextOut(std::string& out) : out_(out) {}
  TextOut& operator<<(const char* s) {
    out_ += s;
    return *this;
  }
  TextOut& operator<<(char c) {
    out_ += c;
    return *this;
  }
  TextOut& number(double v) {
    char buf[32];
    const std::to_chars_result r =
        std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 17);
    out_.append(buf, static_cast<size_t>(r.ptr - buf));
    return *this;
  }
  TextOut& number(long long v) {
    char buf[24];
    const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
    out_.append(buf, static_cast<size_t>(r.ptr - buf));
    return *this;
  }

 private:
  std::string& out_;
};

int color_byte(const MeshWriteOptions& o, int i, int k) {
  const double c = std::clamp(o.vertex_colors(i, k), 0.0, 1.0);
  return static_cast<int>(std::lround(c * 255.0));
}

// One line per vertex, "x y z", then " r g b" and `color_tail` if there are colours.
void text_vertices(TextOut& t, const Mesh& mesh, const MeshWriteOptions& o, bool colors,
                   const char* color_tail) {
  for (int i = 0; i < mesh.V.rows(); ++i) {
    t.number(mesh.V(i, 0)) << ' ';
    t.number(mesh.V(i, 1)) << ' ';
    t.number(mesh.V(i, 2));
    if (colors) {
      for (int k = 0; k < 3; ++k) {
        t << ' ';
        t.number(static_cast<long long>(color_byte(o, i, k)));
      }
      t << color_tail;
    }
    t << '\n';
  }
}

// One line per face, "3 a b c".
void text_faces(TextOut& t, const Mesh& mesh) {
  for (int f = 0; f < mesh.F.rows(); ++f) {
    t << "3 ";
    t.number(static_cast<long long>(mesh.F(f, 0))) << ' ';
    t.number(static_cast<long long>(mesh.F(f, 1))) << ' ';
    t.number(static_cast<long long>(mesh.F(f, 2))) << '\n';
  }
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
  if (ext == "off" || ext == "obj" || ext == "ply") {
    const std::string text = read_file(path);
    raw = ext == "off"   ? read_off(path, text)
          : ext == "obj" ? read_obj(path, text)
                         : read_ply(path, text);
    if (raw.points.empty()) throw InvalidInputError(path, "contains no vertices");
    if (raw.faces.empty()) throw InvalidInputError(path, "contains no faces");
    return raw;
  }
  // STL through OpenMesh (ASCII and binary). OpenMesh takes a file for binary when its size is
  // exactly 84 + 50 * (the triangle count in its header) and reads anything else as ASCII, so a
  // truncated binary file would come out as "no vertices": say what is wrong instead.
  {
    std::ifstream in(path, std::ios::binary);
    char head[84] = {};
    in.read(head, sizeof head);
    const size_t got = static_cast<size_t>(in.gcount());
    size_t k = 0;
    while (k < got && std::isspace(static_cast<unsigned char>(head[k]))) ++k;
    std::string word(head + k, std::min<size_t>(5, got - k));
    std::transform(word.begin(), word.end(), word.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (word != "solid") {  // binary
      if (got < 84)
        throw InvalidInputError(path, "not an STL file (" + std::to_string(size) +
                                          " bytes: no \"solid\" line, too short for binary STL)");
      uint32_t nt = 0;  // little endian
      for (int b = 3; b >= 0; --b) nt = (nt << 8) | static_cast<unsigned char>(head[80 + b]);
      const uint64_t want = 84 + 50 * static_cast<uint64_t>(nt);
      if (want != size)
        throw InvalidInputError(path, "binary STL header announces " + std::to_string(nt) +
                                          " triangles (" + std::to_string(want) +
                                          " bytes) but the file is " + std::to_string(size) +
                                          " bytes (truncated or malformed)");
    }
  }
  SoupImporter importer(raw);
  OpenMesh::IO::Options opt;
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
  if (raw.points.empty()) throw InvalidInputError(path, "contains no vertices");
  if (raw.faces.empty()) throw InvalidInputError(path, "contains no faces");
  return raw;
}

void write_mesh(const std::string& path, const Mesh& mesh, const MeshWriteOptions& options) {
  const std::string ext = file_extension(path);
  const bool colors = options.vertex_colors.rows() == mesh.V.rows() && mesh.V.rows() > 0;
  auto col = [&](int i, int k) { return color_byte(options, i, k); };
  std::string out;
  if (ext == "off") {
    TextOut t(out);
    t << (colors ? "COFF\n" : "OFF\n");
    t.number(static_cast<long long>(mesh.V.rows())) << ' ';
    t.number(static_cast<long long>(mesh.F.rows())) << " 0\n";
    text_vertices(t, mesh, options, colors, " 255");
    text_faces(t, mesh);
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
      out = os.str();
      out.reserve(out.size() + static_cast<size_t>(mesh.V.rows()) * 64 +
                  static_cast<size_t>(mesh.F.rows()) * 24);
      TextOut t(out);
      text_vertices(t, mesh, options, colors, "");
      text_faces(t, mesh);
      for (int e = 0; e < options.edges.rows(); ++e) {
        t.number(static_cast<long long>(options.edges(e, 0))) << ' ';
        t.number(static_cast<long long>(options.edges(e, 1))) << '\n';
      }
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
