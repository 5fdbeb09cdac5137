#include "ground_truth.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "common/atomic_write.h"
#include "common/errors.h"
#include "common/map_io.h"

namespace xparam {
namespace {

struct Line {
  int number;  // 1-based line number in the file
  std::vector<std::string> tokens;
};

// Non-empty lines that are not '#' comments, split on whitespace.
std::vector<Line> data_lines(const std::string& text) {
  std::vector<Line> out;
  std::istringstream in(text);
  std::string s;
  int number = 0;
  while (std::getline(in, s)) {
    ++number;
    const size_t b = s.find_first_not_of(" \t\r");
    if (b == std::string::npos || s[b] == '#') continue;
    Line l{number, {}};
    std::istringstream ls(s);
    std::string t;
    while (ls >> t) l.tokens.push_back(t);
    out.push_back(std::move(l));
  }
  return out;
}

long long parse_int(const std::string& t, const std::string& path, int line) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(t.c_str(), &end, 10);
  if (errno || end == t.c_str() || *end != '\0')
    throw InvalidInputError(path,
                            "line " + std::to_string(line) + ": \"" + t + "\" is not an integer");
  return v;
}

double parse_double(const std::string& t, const std::string& path, int line) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (errno == ERANGE || end == t.c_str() || *end != '\0' || !std::isfinite(v))
    throw InvalidInputError(
        path, "line " + std::to_string(line) + ": \"" + t + "\" is not a finite number");
  return v;
}

// Vertex v as a surface point of its lowest-index face (see first_faces).
SurfacePoint vertex_surface_point(int v, const std::vector<std::pair<int, int>>& face_of) {
  SurfacePoint p;
  p.face = face_of[static_cast<size_t>(v)].first;
  p.bary = Eigen::Vector3d::Unit(face_of[static_cast<size_t>(v)].second);
  return p;
}

// Per vertex: its lowest-index face and its corner there ({-1, -1} if in no face).
std::vector<std::pair<int, int>> first_faces(const Mesh& mesh) {
  std::vector<std::pair<int, int>> face_of(static_cast<size_t>(mesh.num_vertices()), {-1, -1});
  for (int f = mesh.num_faces() - 1; f >= 0; --f)
    for (int k = 0; k < 3; ++k) face_of[static_cast<size_t>(mesh.F(f, k))] = {f, k};
  return face_of;
}

// Number of per-vertex lines a file must have: the source's original or repaired count.
int expected_vertices(size_t lines, const LoadedMesh& source, const std::string& path) {
  const int orig = source.original_vertices(), rep = source.mesh.num_vertices();
  if (static_cast<long long>(lines) == orig) return orig;
  if (static_cast<long long>(lines) == rep) return rep;
  throw InvalidInputError(path, "has " + std::to_string(lines) +
                                    " correspondence lines, expected " + std::to_string(orig) +
                                    " (one per vertex of the source mesh " + source.path + ")");
}

GroundTruth read_becos(const std::vector<Line>& lines, const std::string& path,
                       const LoadedMesh& source, const LoadedMesh& target) {
  GroundTruth gt;
  gt.format = "becos";
  const int n = expected_vertices(lines.size(), source, path);
  gt.skipped = source.mesh.num_vertices() - n;
  const int file_faces = target.report.file_faces;
  if (target.report.triangulated_polygons > 0)
    throw InvalidInputError(path, "face ids cannot be matched: target mesh " + target.path +
                                      " has polygons that load_mesh triangulated");
  for (int i = 0; i < n; ++i) {
    const Line& l = lines[static_cast<size_t>(i)];
    if (l.tokens.size() != 4)
      throw InvalidInputError(path, "line " + std::to_string(l.number) +
                                        ": expected \"face b0 b1 b2\", found " +
                                        std::to_string(l.tokens.size()) + " fields");
    const long long f = parse_int(l.tokens[0], path, l.number);
    if (f == -1) {
      ++gt.skipped;
      continue;
    }
    if (f < 0 || f >= file_faces)
      throw InvalidInputError(path, "line " + std::to_string(l.number) + ": face " +
                                        std::to_string(f) + " is out of range (target mesh " +
                                        target.path + " has " + std::to_string(file_faces) +
                                        " faces)");
    Eigen::Vector3d w;
    for (int k = 0; k < 3; ++k)
      w[k] = parse_double(l.tokens[static_cast<size_t>(k + 1)], path, l.number);
    const double sum = w.sum();
    if (std::abs(sum - 1.0) > 1e-4)
      throw InvalidInputError(path, "line " + std::to_string(l.number) +
                                        ": barycentric coordinates sum to " + std::to_string(sum) +
                                        ", not 1");
    w /= sum;
    const int face = static_cast<int>(f);
    w = file_corner_order(w, face, target.reversed_faces);
    gt.source_vertex.push_back(i);
    gt.target.push_back(SurfacePoint{face, w});
  }
  return gt;
}

GroundTruth read_vertex_map(const std::vector<Line>& lines, const std::string& path,
                            const LoadedMesh& source, const LoadedMesh& target) {
  GroundTruth gt;
  gt.format = "vertex_map";
  const int n = expected_vertices(lines.size(), source, path);
  gt.skipped = source.mesh.num_vertices() - n;
  const auto face_of = first_faces(target.mesh);
  for (int i = 0; i < n; ++i) {
    const Line& l = lines[static_cast<size_t>(i)];
    if (l.tokens.size() != 1)
      throw InvalidInputError(path, "line " + std::to_string(l.number) +
                                        ": expected one target vertex id, found " +
                                        std::to_string(l.tokens.size()) + " fields");
    const long long v = parse_int(l.tokens[0], path, l.number);
    if (v == -1) {
      ++gt.skipped;
      continue;
    }
    if (v < 0 || v >= target.original_vertices())
      throw InvalidInputError(path, "line " + std::to_string(l.number) + ": vertex " +
                                        std::to_string(v) + " is out of range (target mesh " +
                                        target.path + " has " +
                                        std::to_string(target.original_vertices()) + " vertices)");
    gt.source_vertex.push_back(i);
    gt.target.push_back(vertex_surface_point(static_cast<int>(v), face_of));
  }
  return gt;
}

std::vector<long long> read_vts(const std::string& path, int vertices, const std::string& mesh) {
  const std::vector<Line> lines = data_lines(read_file(path));
  if (lines.empty()) throw InvalidInputError(path, "has no vertex ids");
  std::vector<long long> ids;
  ids.reserve(lines.size());
  for (const Line& l : lines) {
    if (l.tokens.size() != 1)
      throw InvalidInputError(path, "line " + std::to_string(l.number) +
                                        ": expected one 1-based vertex id, found " +
                                        std::to_string(l.tokens.size()) + " fields");
    const long long v = parse_int(l.tokens[0], path, l.number);
    if (v < 1 || v > vertices)
      throw InvalidInputError(path, "line " + std::to_string(l.number) + ": vertex " +
                                        std::to_string(v) + " is out of range 1.." +
                                        std::to_string(vertices) + " (1-based ids of " + mesh +
                                        ")");
    ids.push_back(v - 1);
  }
  return ids;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

std::vector<std::string> ground_truth_files(const std::string& spec) {
  if (spec.empty() || spec == "identity") return {};
  const size_t comma = spec.find(',');
  if (comma == std::string::npos) return {spec};
  return {spec.substr(0, comma), spec.substr(comma + 1)};
}

GroundTruth read_ground_truth(const std::string& spec, const LoadedMesh& source,
                              const LoadedMesh& target) {
  if (spec == "identity") {
    if (source.original_vertices() != target.original_vertices())
      throw InvalidInputError("--ground-truth identity",
                              "source mesh " + source.path + " has " +
                                  std::to_string(source.original_vertices()) +
                                  " vertices but target mesh " + target.path + " has " +
                                  std::to_string(target.original_vertices()));
    GroundTruth gt = ground_truth_from_map(
        identity_surface_map(source.mesh.num_vertices(), source.original_vertices(), target.mesh),
        "identity");
    return gt;
  }
  const std::vector<std::string> files = ground_truth_files(spec);
  if (files.size() == 2) {
    for (const auto& f : files)
      if (!ends_with(f, ".vts"))
        throw InvalidInputError(f, "a two-file ground truth must be SRC.vts,TGT.vts");
    const std::vector<long long> s = read_vts(files[0], source.original_vertices(), source.path);
    const std::vector<long long> t = read_vts(files[1], target.original_vertices(), target.path);
    if (s.size() != t.size())
      throw InvalidInputError(files[1], "has " + std::to_string(t.size()) + " vertex ids but " +
                                            files[0] + " has " + std::to_string(s.size()) +
                                            " (line k of one corresponds to line k of the other)");
    GroundTruth gt;
    gt.format = "vts";
    const auto face_of = first_faces(target.mesh);
    for (size_t k = 0; k < s.size(); ++k) {
      gt.source_vertex.push_back(static_cast<int>(s[k]));
      gt.target.push_back(vertex_surface_point(static_cast<int>(t[k]), face_of));
    }
    return gt;
  }
  const std::string& path = files[0];
  if (ends_with(path, ".vts"))
    throw InvalidInputError(path,
                            "a .vts ground truth needs both lists: --ground-truth SRC.vts,TGT.vts");
  const std::string text = read_file(path);
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) throw InvalidInputError(path, "file is empty");
  if (text[first] == '{') {
    json doc;
    try {
      doc = json::parse(text);
    } catch (const json::parse_error& e) {
      throw InvalidInputError(path, "not valid JSON (byte " + std::to_string(e.byte) + ")");
    }
    if (doc.contains("schema")) doc = parse_json_document(text, path, "map", kMapSchemaMajor);
    // Arrays may cover the original or the repaired source vertices.
    const json* arr = doc.contains("target_face")
                          ? &doc["target_face"]
                          : (doc.contains("position") ? &doc["position"] : nullptr);
    int n = source.mesh.num_vertices();
    if (arr && arr->is_array() && static_cast<long long>(arr->size()) == source.original_vertices())
      n = source.original_vertices();
    SurfaceMap map = surface_map_from_json(doc, path, n, target, true);
    map.target_face.resize(static_cast<size_t>(source.mesh.num_vertices()), -1);
    map.bary.resize(static_cast<size_t>(source.mesh.num_vertices()), Eigen::Vector3d::Zero());
    map.position.resize(static_cast<size_t>(source.mesh.num_vertices()), Eigen::Vector3d::Zero());
    return ground_truth_from_map(map, "map");
  }
  const std::vector<Line> lines = data_lines(text);
  if (lines.empty()) throw InvalidInputError(path, "has no correspondence lines");
  const size_t fields = lines.front().tokens.size();
  if (fields == 4) return read_becos(lines, path, source, target);
  if (fields == 1) return read_vertex_map(lines, path, source, target);
  throw InvalidInputError(path, "line " + std::to_string(lines.front().number) +
                                    ": expected \"face b0 b1 b2\" (BeCoS) or one target vertex "
                                    "id, found " +
                                    std::to_string(fields) + " fields");
}

std::vector<int> read_face_parts(const std::string& path, int source_faces, int* overlapping) {
  const json doc = read_json_document(path, "parts", 1);
  const json& parts = require_array(doc, path, "parts");
  std::vector<int> label(static_cast<size_t>(source_faces), -1);
  int overlaps = 0;
  for (size_t p = 0; p < parts.size(); ++p) {
    const json& part = parts[p];
    const std::string where = "parts[" + std::to_string(p) + "]";
    if (!part.is_object()) throw InvalidInputError(path, where + " must be an object");
    const json* faces = nullptr;
    auto src = part.find("source");
    if (src != part.end() && src->is_object() && src->contains("core_faces"))
      faces = &(*src)["core_faces"];
    else if (part.contains("source_faces"))
      faces = &part["source_faces"];
    if (!faces) throw InvalidInputError(path, where + " has no \"source_faces\"");
    if (!faces->is_array()) throw InvalidInputError(path, where + ": faces must be an array");
    for (const json& f : *faces) {
      if (!f.is_number_integer() || f.get<long long>() < 0 || f.get<long long>() >= source_faces)
        throw InvalidInputError(path, where + ": face " + f.dump() +
                                          " is out of range (the source mesh has " +
                                          std::to_string(source_faces) + " faces)");
      int& l = label[static_cast<size_t>(f.get<long long>())];
      if (l < 0)
        l = static_cast<int>(p);
      else if (l != static_cast<int>(p))
        ++overlaps;
    }
  }
  if (overlapping) *overlapping = overlaps;
  return label;
}

}  // namespace xparam
