#include "stages/report/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <locale>
#include <map>
#include <numeric>
#include <sstream>

#include "common/atomic_write.h"
#include "common/color_maps.h"
#include "common/errors.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/sha256.h"

namespace xparam {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector2d;
using Eigen::Vector3d;

const Vector3d kSurfaceGrey(0.82, 0.82, 0.84);
const Vector3d kFlipRed(0.86, 0.12, 0.10);
const Vector3d kDegenerateBlack(0.08, 0.08, 0.08);
const Vector3d kSkeletonColor(0.12, 0.12, 0.14);

// ---------------------------------------------------------------------------------------------
// Formatting.

std::string num(double v, int digits = 4) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(digits) << v;
  return s.str();
}

std::string json_scalar(const json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  if (v.is_number_float()) return num(v.get<double>());
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_null()) return "null";
  if (v.is_array()) {
    if (v.size() > 8) return "[" + std::to_string(v.size()) + " entries]";
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + json_scalar(v[i]);
    return s + "]";
  }
  return v.dump();
}

// Nested objects flattened to dotted keys, in the (sorted) key order of nlohmann::json.
void flatten(const json& j, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
    return;
  }
  out.emplace_back(prefix, json_scalar(j));
}

std::string kv_table(const json& j, const std::vector<std::string>& skip = {}) {
  std::vector<std::pair<std::string, std::string>> rows;
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (std::find(skip.begin(), skip.end(), it.key()) == skip.end())
        flatten(it.value(), it.key(), rows);
  }
  if (rows.empty()) return "<p class=\"note\">(none)</p>\n";
  std::string s = "<table class=\"kv\">\n";
  for (const auto& [k, v] : rows)
    s += "<tr><th>" + html_escape(k) + "</th><td>" + html_escape(v) + "</td></tr>\n";
  return s + "</table>\n";
}

std::string basename(const std::string& p) { return fs::path(p).filename().string(); }

// ---------------------------------------------------------------------------------------------
// Inputs.

struct StageDoc {
  std::string label;       // "source skeleton"
  std::string timing_key;  // "skeletonize-source": OUT/.timings/<key>.txt
  std::string path;
  json doc;
  double seconds = std::numeric_limits<double>::quiet_NaN();  // wall time, if recorded
};

struct Inputs {
  LoadedMesh source, target;
  json map_doc;
  SurfaceMap map;
  std::optional<Segmentation> seg;
  std::optional<Skeleton> sskel, tskel;
  std::optional<SkeletonMatch> match;
  std::optional<Embedding> emb;
  std::optional<PartMapSet> pmap;
  json metrics;  // null if none
  Eigen::VectorXd errors;
  bool has_errors = false;
  std::vector<std::string> errors_notes;  // the errors file's leading '#' lines
  std::vector<StageDoc> stages;
};

void require_mesh_counts(const std::string& path, const std::string& which, int vertices, int faces,
                         const Mesh& mesh) {
  if (vertices != mesh.num_vertices() || faces != mesh.num_faces())
    throw InvalidInputError(
        path, "was made for a " + which + " mesh with " + std::to_string(vertices) +
                  " vertices and " + std::to_string(faces) + " faces, the " + which + " mesh has " +
                  std::to_string(mesh.num_vertices()) + " and " + std::to_string(mesh.num_faces()));
}

Inputs load_inputs(const ReportFiles& f) {
  Inputs in;
  in.source = load_mesh(f.source_mesh, MeshLoadOptions());
  in.target = load_mesh(f.target_mesh, MeshLoadOptions());
  const Mesh& S = in.source.mesh;
  const Mesh& T = in.target.mesh;
  auto check_meshes = [&](const json& doc, const std::string& path) {
    require_made_from(doc, path, "source_mesh", f.source_mesh, in.source.sha256);
    require_made_from(doc, path, "target_mesh", f.target_mesh, in.target.sha256);
  };

  // The intermediates must come from one run: each was made from the files given beside it.
  auto made_from = [&](const json& doc, const std::string& path, const std::string& role,
                       const std::string& input) {
    if (!input.empty()) require_made_from(doc, path, role, input, sha256_file(input));
  };
  auto stage_doc = [&](const std::string& label, const std::string& key, const std::string& path,
                       const std::string& kind, int major) -> const json& {
    in.stages.push_back({label, key, path, read_json_document(path, kind, major)});
    return in.stages.back().doc;
  };

  if (!f.source_skel.empty()) {
    const json sd = stage_doc("source skeleton", "skeletonize-source", f.source_skel, "skeleton",
                              kSkeletonSchemaMajor);
    require_made_from(sd, f.source_skel, "mesh", f.source_mesh, in.source.sha256);
    in.sskel = parse_fields(f.source_skel, [&] { return skeleton_from_json(sd, f.source_skel); });
    if (in.sskel->mesh_vertices != S.num_vertices())
      throw InvalidInputError(
          f.source_skel, "was made for a mesh with " + std::to_string(in.sskel->mesh_vertices) +
                             " vertices, the source mesh has " + std::to_string(S.num_vertices()));
    const json td = stage_doc("target skeleton", "skeletonize-target", f.target_skel, "skeleton",
                              kSkeletonSchemaMajor);
    require_made_from(td, f.target_skel, "mesh", f.target_mesh, in.target.sha256);
    in.tskel = parse_fields(f.target_skel, [&] { return skeleton_from_json(td, f.target_skel); });
    if (in.tskel->mesh_vertices != T.num_vertices())
      throw InvalidInputError(
          f.target_skel, "was made for a mesh with " + std::to_string(in.tskel->mesh_vertices) +
                             " vertices, the target mesh has " + std::to_string(T.num_vertices()));
    const json md = stage_doc("skeleton match", "skelmatch", f.match, "match", kMatchSchemaMajor);
    made_from(md, f.match, "source_skeleton", f.source_skel);
    made_from(md, f.match, "target_skeleton", f.target_skel);
    in.match = parse_fields(
        f.match, [&] { return skeleton_match_from_json(md, f.match, *in.sskel, *in.tskel); });
  }
  if (!f.parts.empty()) {
    const json pd = stage_doc("segmentation", "segment", f.parts, "parts", kPartsSchemaMajor);
    check_meshes(pd, f.parts);
    made_from(pd, f.parts, "match", f.match);
    in.seg = parse_fields(f.parts, [&] { return segmentation_from_json(pd, f.parts); });
    require_mesh_counts(f.parts, "source", in.seg->source_vertices, in.seg->source_faces, S);
    require_mesh_counts(f.parts, "target", in.seg->target_vertices, in.seg->target_faces, T);
  }
  if (!f.embedding.empty()) {
    const json ed =
        stage_doc("disk embedding", "embed", f.embedding, "embedding", kEmbeddingSchemaMajor);
    check_meshes(ed, f.embedding);
    made_from(ed, f.embedding, "parts", f.parts);
    in.emb = parse_fields(f.embedding, [&] { return embedding_from_json(ed, f.embedding); });
    require_mesh_counts(f.embedding, "source", in.emb->source_vertices, in.emb->source_faces, S);
    require_mesh_counts(f.embedding, "target", in.emb->target_vertices, in.emb->target_faces, T);
    const json rd =
        stage_doc("relaxed part maps", "relax", f.partmap, "partmap", kPartMapSchemaMajor);
    check_meshes(rd, f.partmap);
    made_from(rd, f.partmap, "embedding", f.embedding);
    made_from(rd, f.partmap, "parts", f.parts);
    in.pmap = parse_fields(f.partmap, [&] { return partmap_from_json(rd, f.partmap); });
    require_mesh_counts(f.partmap, "source", in.pmap->source_vertices, in.pmap->source_faces, S);
    require_mesh_counts(f.partmap, "target", in.pmap->target_vertices, in.pmap->target_faces, T);
    for (const PartMap& pm : in.pmap->parts)
      for (int g : pm.target_vertices)
        if (g >= T.num_vertices())
          throw InvalidInputError(
              f.partmap, "part " + std::to_string(pm.id) + ": target vertex id out of range");
  }
  if (!f.smoothed.empty()) {
    const json sd = stage_doc("smoothed map", "smooth", f.smoothed, "smoothed", 1);
    check_meshes(sd, f.smoothed);
    made_from(sd, f.smoothed, "partmap", f.partmap);
    made_from(sd, f.smoothed, "parts", f.parts);
  }
  {
    const json& md = stage_doc("map", "reproject", f.map, "map", kMapSchemaMajor);
    check_meshes(md, f.map);
    made_from(md, f.map, "smoothed", f.smoothed);
    in.map_doc = md;
    in.map = parse_fields(f.map, [&] {
      return surface_map_from_json(in.map_doc, f.map, S.num_vertices(), in.target);
    });
  }
  if (!f.metrics.empty()) {
    in.metrics = stage_doc("metrics", "evaluate", f.metrics, "metrics", 1);
    check_meshes(in.metrics, f.metrics);
    made_from(in.metrics, f.metrics, "map", f.map);
  }
  if (!f.ground_truth_errors.empty()) {
    const std::string text = read_file(f.ground_truth_errors);
    in.errors_notes = leading_comments(text);
    Eigen::VectorXd e = parse_vertex_values(text, f.ground_truth_errors);
    const int nv = S.num_vertices(), nfile = in.source.report.file_vertices;
    if (e.size() != nv && e.size() != nfile)
      throw InvalidInputError(f.ground_truth_errors, "has " + std::to_string(e.size()) +
                                                         " values, the source mesh has " +
                                                         std::to_string(nv) + " vertices");
    in.errors = Eigen::VectorXd::Constant(nv, std::numeric_limits<double>::quiet_NaN());
    in.errors.head(e.size()) = e;
    in.has_errors = true;
  }
  // Wall times recorded beside the run (not in the documents, which are byte-identical across
  // runs). A missing file is no error ("—" in the table); an unreadable one is warned about.
  if (!f.timings_dir.empty())
    for (StageDoc& d : in.stages) {
      const fs::path p = fs::path(f.timings_dir) / (d.timing_key + ".txt");
      std::error_code e;
      if (!fs::is_regular_file(p, e)) continue;
      try {
        d.seconds = parse_timing_seconds(read_file(p.string()));
      } catch (const std::exception& x) {
        d.seconds = std::numeric_limits<double>::quiet_NaN();
      }
      if (std::isnan(d.seconds))
        log_warning(p.string() + ": no wall time (a number of seconds) in it; shown as \u2014");
    }
  return in;
}

// ---------------------------------------------------------------------------------------------
// Figures.

RenderMesh plain_mesh(const Mesh& m) {
  RenderMesh r;
  r.V = m.V;
  r.F = m.F;
  return r;
}

Image colour_bar(double lo, double hi, ColorMap cm, const std::string& label) {
  const int w = 420, h = 46, x0 = 10, bar_w = 400, bar_h = 14;
  Image img(w, h);
  for (int x = 0; x < bar_w; ++x) {
    const Vector3d c = colormap(x / (bar_w - 1.0), cm);
    for (int y = 0; y < bar_h; ++y) {
      std::uint8_t* p = img.at(x0 + x, 4 + y);
      for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::lround(255 * c[k]));
    }
  }
  const Vector3d ink(0.2, 0.2, 0.2);
  draw_text(img, x0, 24, num(lo, 3), ink, 2);
  const std::string h_text = num(hi, 3);
  draw_text(img, x0 + bar_w - text_width(h_text, 2), 24, h_text, ink, 2);
  draw_text(img, x0 + bar_w / 2 - text_width(label, 2) / 2, 24, label, ink, 2);
  return img;
}

RenderScene skeleton_scene(const Mesh& mesh, const Skeleton& sk, const SkeletonMatch& match,
                           bool source_side) {
  RenderScene scene;
  RenderMesh m = plain_mesh(mesh);
  m.alpha = 0.28;
  scene.meshes.push_back(std::move(m));
  const int nn = static_cast<int>(sk.nodes.size());
  RenderLines lines;
  lines.P.resize(nn, 3);
  for (int i = 0; i < nn; ++i)
    lines.P.row(i) = sk.nodes[static_cast<size_t>(i)].position.transpose();
  lines.E.resize(static_cast<Eigen::Index>(sk.edges.size()), 2);
  for (size_t e = 0; e < sk.edges.size(); ++e)
    lines.E.row(static_cast<Eigen::Index>(e)) << sk.edges[e][0], sk.edges[e][1];
  lines.color = kSkeletonColor;
  lines.width = 2.2;
  lines.on_top = true;
  RenderPoints nodes;
  nodes.P = lines.P;
  nodes.color = kSkeletonColor;
  nodes.radius = 1.6;
  nodes.outline = 0;
  scene.lines.push_back(std::move(lines));
  scene.points.push_back(std::move(nodes));

  // Features: matched ones in the pair's colour with the pair index, unmatched ones white.
  std::map<int, int> pair_of;  // node -> pair index
  for (size_t k = 0; k < match.pairs.size(); ++k)
    pair_of[source_side ? match.pairs[k].source : match.pairs[k].target] = static_cast<int>(k);
  std::vector<int> features = sk.terminals;
  features.insert(features.end(), sk.junctions.begin(), sk.junctions.end());
  for (const auto& [node, k] : pair_of) features.push_back(node);
  std::sort(features.begin(), features.end());
  features.erase(std::unique(features.begin(), features.end()), features.end());
  RenderPoints matched, unmatched;
  std::vector<Vector3d> mp, mc, up;
  for (int node : features) {
    if (node < 0 || node >= nn) continue;
    const Vector3d p = sk.nodes[static_cast<size_t>(node)].position;
    auto it = pair_of.find(node);
    if (it == pair_of.end()) {
      up.push_back(p);
      continue;
    }
    mp.push_back(p);
    mc.push_back(categorical_color(it->second));
    RenderLabel l;
    l.position = p;
    l.text = std::to_string(it->second);
    l.offset = Vector2d(7, 6);
    scene.labels.push_back(std::move(l));
  }
  auto rows = [](const std::vector<Vector3d>& v) {
    Eigen::MatrixXd M(static_cast<Eigen::Index>(v.size()), 3);
    for (size_t i = 0; i < v.size(); ++i) M.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
    return M;
  };
  unmatched.P = rows(up);
  unmatched.color = Vector3d(1, 1, 1);
  unmatched.radius = 4.5;
  unmatched.outline = 1.5;
  matched.P = rows(mp);
  matched.colors = rows(mc);
  matched.radius = 6;
  matched.outline = 1.3;
  scene.points.push_back(std::move(unmatched));
  scene.points.push_back(std::move(matched));
  return scene;
}

RenderScene parts_scene(const Mesh& mesh, const std::vector<int>& face_part) {
  RenderScene scene;
  RenderMesh m = plain_mesh(mesh);
  m.face_colors.resize(mesh.num_faces(), 3);
  std::map<int, std::pair<Vector3d, int>> centroid;  // part -> (sum, count)
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int p = face_part[static_cast<size_t>(f)];
    m.face_colors.row(f) = categorical_color(p).transpose();
    if (p < 0) continue;
    auto& c = centroid[p];
    if (c.second == 0) c.first.setZero();
    for (int k = 0; k < 3; ++k) c.first += mesh.V.row(mesh.F(f, k)).transpose();
    c.second += 3;
  }
  scene.meshes.push_back(std::move(m));
  for (const auto& [p, c] : centroid) {
    const Vector3d mean = c.first / c.second;
    // Label at the part's vertex nearest to its centroid (on the surface).
    double best = std::numeric_limits<double>::infinity();
    Vector3d at = mean;
    for (int f = 0; f < mesh.num_faces(); ++f) {
      if (face_part[static_cast<size_t>(f)] != p) continue;
      for (int k = 0; k < 3; ++k) {
        const Vector3d v = mesh.V.row(mesh.F(f, k)).transpose();
        const double d = (v - mean).squaredNorm();
        if (d < best) {
          best = d;
          at = v;
        }
      }
    }
    RenderLabel l;
    l.position = at;
    l.text = "P" + std::to_string(p);
    l.offset = Vector2d(-8, -6);
    scene.labels.push_back(std::move(l));
  }
  return scene;
}

// A flat 2D mesh (uv, 0) for a disk panel.
RenderMesh disk_mesh(const Eigen::MatrixXd& uv, const Eigen::MatrixXi& F,
                     const Eigen::MatrixXd& face_colors) {
  RenderMesh m;
  m.V = Eigen::MatrixXd::Zero(uv.rows(), 3);
  m.V.leftCols(2) = uv;
  m.F = F;
  m.face_colors = face_colors;
  m.shading = Shading::kUnlit;
  m.wireframe = true;
  m.wire_width = 0.6;
  m.wire_color = Vector3d(0.25, 0.25, 0.28);
  return m;
}

double signed_area_2d(const Eigen::MatrixXd& uv, int a, int b, int c) {
  const Vector2d p = uv.row(a).transpose(), q = uv.row(b).transpose(), r = uv.row(c).transpose();
  return 0.5 * ((q - p).x() * (r - p).y() - (q - p).y() * (r - p).x());
}

Eigen::MatrixXd disk_face_colors(const Eigen::MatrixXd& uv, const Eigen::MatrixXi& F,
                                 const std::vector<int>& global_vertex, const Vector3d& base,
                                 int* flipped) {
  Eigen::MatrixXd C(F.rows(), 3);
  const Vector3d light = 0.35 * base + 0.65 * Vector3d::Ones();
  int nflip = 0;
  for (int t = 0; t < F.rows(); ++t) {
    bool fan = false;
    for (int k = 0; k < 3; ++k) fan = fan || global_vertex[static_cast<size_t>(F(t, k))] < 0;
    Vector3d c = fan ? Vector3d(0.72, 0.72, 0.72) : light;
    if (signed_area_2d(uv, F(t, 0), F(t, 1), F(t, 2)) < 0) {
      c = kFlipRed;
      ++nflip;
    }
    C.row(t) = c.transpose();
  }
  if (flipped) *flipped = nflip;
  return C;
}

RenderPoints circle_points(const std::vector<double>& angles) {
  RenderPoints p;
  p.P.resize(static_cast<Eigen::Index>(angles.size()), 3);
  for (size_t i = 0; i < angles.size(); ++i)
    p.P.row(static_cast<Eigen::Index>(i)) << std::cos(angles[i]), std::sin(angles[i]), 0;
  p.color = Vector3d(0.95, 0.5, 0.05);
  p.radius = 5;
  return p;
}

struct DiskFigure {
  Image image;
  int source_flipped_initial = 0, source_flipped_relaxed = 0, target_flipped = 0;
};

DiskFigure disk_figure(const EmbeddedPart& ep, const PartMap& pm, const ReportOptions& o,
                       const RenderOptions& ro) {
  DiskFigure out;
  const Vector3d base = categorical_color(ep.id);
  const std::vector<int>& tgv = pm.target_vertices;
  const Eigen::MatrixXd tcol =
      disk_face_colors(pm.target_uv, pm.target_faces, tgv, base, &out.target_flipped);
  const Eigen::MatrixXd scol0 = disk_face_colors(ep.source.uv, ep.source.faces, ep.source.vertices,
                                                 base, &out.source_flipped_initial);
  const bool relaxed_ok = pm.uv.rows() == ep.source.uv.rows();
  Eigen::MatrixXd scol1;
  if (relaxed_ok)
    scol1 = disk_face_colors(pm.uv, ep.source.faces, ep.source.vertices, base,
                             &out.source_flipped_relaxed);

  RenderOptions r = ro;
  r.fit_box = Eigen::AlignedBox3d(Vector3d(-1.06, -1.06, -0.1), Vector3d(1.06, 1.06, 0.1));
  r.margin = 0.02;
  const View front = named_view("front");
  const int s = o.disk_panel;
  // The target's matching points sit at their angles plus embed's twist (the turned disk).
  std::vector<double> target_angles = ep.matching_angles;
  for (double& a : target_angles) a += ep.twist;
  auto panel = [&](RenderScene scene, const std::string& title, const std::vector<double>& angles) {
    scene.points.push_back(circle_points(angles));
    return titled(render_view(scene, front, s, s, r), title);
  };
  std::vector<Image> panels;
  {
    RenderScene sc;
    sc.meshes.push_back(disk_mesh(pm.target_uv, pm.target_faces, tcol));
    panels.push_back(panel(sc, "TARGET DISK", target_angles));
  }
  {
    RenderScene sc;
    sc.meshes.push_back(disk_mesh(ep.source.uv, ep.source.faces, scol0));
    panels.push_back(panel(sc, "SOURCE INITIAL", ep.matching_angles));
  }
  if (relaxed_ok) {
    RenderScene sc;
    sc.meshes.push_back(disk_mesh(pm.uv, ep.source.faces, scol1));
    panels.push_back(panel(sc, "SOURCE RELAXED", ep.matching_angles));
    // Source triangles (relaxed) drawn over the target disk.
    RenderScene ov;
    RenderMesh t =
        disk_mesh(pm.target_uv, pm.target_faces, Eigen::MatrixXd::Ones(pm.target_faces.rows(), 3));
    t.wire_color = Vector3d(0.72, 0.72, 0.74);
    t.wire_width = 0.5;
    ov.meshes.push_back(std::move(t));
    std::vector<std::pair<int, int>> edges;
    for (int f = 0; f < ep.source.faces.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        int a = ep.source.faces(f, k), b = ep.source.faces(f, (k + 1) % 3);
        if (a > b) std::swap(a, b);
        edges.emplace_back(a, b);
      }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    RenderLines L;
    L.P = Eigen::MatrixXd::Zero(pm.uv.rows(), 3);
    L.P.leftCols(2) = pm.uv;
    L.E.resize(static_cast<Eigen::Index>(edges.size()), 2);
    for (size_t e = 0; e < edges.size(); ++e)
      L.E.row(static_cast<Eigen::Index>(e)) << edges[e].first, edges[e].second;
    L.color = 0.75 * base;
    L.width = 0.7;
    L.on_top = true;
    ov.lines.push_back(std::move(L));
    panels.push_back(panel(ov, "SOURCE OVER TARGET", ep.matching_angles));
  }
  out.image = compose_grid(panels, 0, 6);
  return out;
}

// ---------------------------------------------------------------------------------------------
// The page.

const char* kStyle = R"(body{font-family:sans-serif;margin:24px;max-width:1240px;color:#222}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:2em;border-bottom:1px solid #ccc}
h3{font-size:1.0em}img{max-width:100%;height:auto;border:1px solid #ddd}
table{border-collapse:collapse;margin:6px 0 14px 0;font-size:0.88em;max-width:100%}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:left;vertical-align:top}
th{background:#f3f3f3;font-weight:600}td.n{text-align:right;font-family:monospace}
table.kv th{min-width:14em}table.stages{table-layout:fixed;width:100%;font-size:0.8em}
table.stages td{overflow-wrap:anywhere}p.note{color:#666;font-size:0.9em}nav a{margin-right:1em}
.swatch{display:inline-block;width:1em;height:1em;border:1px solid #888;vertical-align:middle}
)";

std::string swatch(const Vector3d& c) {
  std::ostringstream s;
  s << "<span class=\"swatch\" style=\"background:rgb(" << std::lround(255 * c[0]) << ","
    << std::lround(255 * c[1]) << "," << std::lround(255 * c[2]) << ")\"></span>";
  return s.str();
}

std::string img_tag(const std::string& file, const Image& img, const std::string& alt) {
  return "<p><img src=\"" + html_escape(file) + "\" width=\"" + std::to_string(img.width) +
         "\" height=\"" + std::to_string(img.height) + "\" alt=\"" + html_escape(alt) + "\"></p>\n";
}

std::string curve_svg(const json& curve) {
  // [[threshold, fraction], ...] as a polyline, x: 0..0.25, y: 0..1.
  const int w = 360, h = 220, l = 44, b = 30, r = 12, t = 10;
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h
    << "\" style=\"border:1px solid #ddd;background:#fff\">\n";
  auto X = [&](double x) { return l + (w - l - r) * x / 0.25; };
  auto Y = [&](double y) { return h - b - (h - b - t) * y; };
  for (int i = 0; i <= 5; ++i) {
    const double x = 0.05 * i, y = 0.2 * i;
    s << "<line x1=\"" << X(x) << "\" y1=\"" << Y(0) << "\" x2=\"" << X(x) << "\" y2=\"" << Y(1)
      << "\" stroke=\"#eee\"/>\n";
    s << "<line x1=\"" << X(0) << "\" y1=\"" << Y(y) << "\" x2=\"" << X(0.25) << "\" y2=\"" << Y(y)
      << "\" stroke=\"#eee\"/>\n";
    s << "<text x=\"" << X(x) << "\" y=\"" << h - 12
      << "\" font-size=\"10\" text-anchor=\"middle\">" << num(x, 2) << "</text>\n";
    s << "<text x=\"" << l - 4 << "\" y=\"" << Y(y) + 3
      << "\" font-size=\"10\" text-anchor=\"end\">" << num(y, 2) << "</text>\n";
  }
  s << "<polyline fill=\"none\" stroke=\"#c0392b\" stroke-width=\"2\" points=\"";
  for (const auto& p : curve)
    if (p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number())
      s << X(p[0].get<double>()) << "," << Y(p[1].get<double>()) << " ";
  s << "\"/>\n<text x=\"" << (l + w - r) / 2 << "\" y=\"" << h - 1
    << "\" font-size=\"10\" text-anchor=\"middle\">geodesic error / sqrt(area)</text>\n</svg>\n";
  return s.str();
}

std::string metrics_html(const json& m) {
  std::string s;
  json summary = json::object();
  for (const char* k : {"coverage", "covered_vertices", "source_vertices", "flipped_count",
                        "flipped_fraction", "degenerate_count", "degenerate_source_faces",
                        "unmapped_faces", "source_faces", "target_vertices", "target_faces"})
    if (m.contains(k)) summary[k] = m[k];
  if (m.contains("coverage_failures")) summary["coverage_failures"] = m["coverage_failures"];
  s += "<h3>Coverage and flips</h3>\n" + kv_table(summary);
  if (m.contains("distortion") && m["distortion"].is_object()) {
    const json& d = m["distortion"];
    s += "<h3>Distortion (per source triangle, from the singular values of the map's "
         "Jacobian)</h3>\n<table><tr><th>measure</th>";
    const std::vector<std::string> cols = {"mean", "median", "p95", "max", "area_weighted_mean",
                                           "count"};
    for (const auto& c : cols) s += "<th>" + c + "</th>";
    s += "</tr>\n";
    json scalars = json::object();
    for (auto it = d.begin(); it != d.end(); ++it) {
      if (!it.value().is_object()) {
        scalars[it.key()] = it.value();
        continue;
      }
      s += "<tr><th>" + html_escape(it.key()) + "</th>";
      for (const auto& c : cols)
        s += "<td class=\"n\">" +
             (it.value().contains(c) ? html_escape(json_scalar(it.value()[c])) : "") + "</td>";
      s += "</tr>\n";
    }
    s += "</table>\n" + kv_table(scalars);
  }
  if (m.contains("seams"))
    s += "<h3>Seams (continuity across part boundaries)</h3>\n" + kv_table(m["seams"]);
  if (m.contains("ground_truth") && m["ground_truth"].is_object()) {
    s += "<h3>Ground truth</h3>\n" + kv_table(m["ground_truth"], {"curve"});
    if (m["ground_truth"].contains("curve") && m["ground_truth"]["curve"].is_array())
      s += "<p>Cumulative fraction of correspondences within an error threshold (Kim et al. "
           "2011):</p>\n" +
           curve_svg(m["ground_truth"]["curve"]);
  }
  json rest = json::object();
  for (auto it = m.begin(); it != m.end(); ++it) {
    const std::string& k = it.key();
    if (k == "schema" || k == "provenance" || k == "distortion" || k == "seams" ||
        k == "ground_truth" || k == "coverage_failures" || summary.contains(k))
      continue;
    rest[k] = it.value();
  }
  if (!rest.empty()) s += "<h3>Other</h3>\n" + kv_table(rest);
  return s;
}

std::string timing_of(const StageDoc& d) {
  if (!std::isnan(d.seconds)) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f s", d.seconds);
    return buf;
  }
  const json prov = d.doc.contains("provenance") ? d.doc["provenance"] : json::object();
  for (const char* k : {"timing", "timings", "seconds", "elapsed_seconds", "wall_seconds"})
    if (prov.contains(k)) {
      std::vector<std::pair<std::string, std::string>> rows;
      flatten(prov[k], k, rows);
      std::string s;
      for (const auto& [a, b] : rows) s += (s.empty() ? "" : "<br>") + html_escape(a + " = " + b);
      return s;
    }
  return "\u2014";
}

std::string stages_html(const std::vector<StageDoc>& stages) {
  std::string s =
      "<table class=\"stages\" id=\"timings\"><colgroup><col style=\"width:13%\"><col "
      "style=\"width:11%\">"
      "<col style=\"width:34%\"><col style=\"width:20%\"><col style=\"width:15%\">"
      "<col style=\"width:7%\"></colgroup>\n<tr><th>file</th><th>tool / version</th>"
      "<th>parameters</th><th>inputs</th><th>other provenance</th><th>wall time</th></tr>\n";
  for (const StageDoc& d : stages) {
    const json prov = d.doc.contains("provenance") ? d.doc["provenance"] : json::object();
    s += "<tr><td><b>" + html_escape(d.label) + "</b><br>" + html_escape(basename(d.path)) +
         "<br><span class=\"note\">" + html_escape(d.doc.value("schema", std::string())) +
         "</span></td>";
    s += "<td>" + html_escape(prov.value("tool", std::string("?"))) + "<br>" +
         html_escape(prov.value("version", std::string("?"))) + "</td>";
    std::vector<std::pair<std::string, std::string>> rows;
    if (prov.contains("parameters")) flatten(prov["parameters"], "", rows);
    s += "<td>";
    for (size_t r = 0; r < rows.size(); ++r)
      s += std::string(r ? " &middot; " : "") + html_escape(rows[r].first + "=" + rows[r].second);
    s += "</td><td>";
    if (prov.contains("inputs") && prov["inputs"].is_array())
      for (const auto& i : prov["inputs"]) {
        const std::string sha = i.value("sha256", std::string());
        s += html_escape(i.value("role", std::string("?")) + ": " +
                         basename(i.value("path", std::string()))) +
             " <span class=\"note\">" + html_escape(sha.substr(0, 10)) + "</span><br>";
      }
    s += "</td><td>";
    rows.clear();
    for (auto it = prov.begin(); it != prov.end(); ++it) {
      const std::string& k = it.key();
      if (k == "tool" || k == "version" || k == "parameters" || k == "inputs" || k == "timing" ||
          k == "timings" || k == "seconds")
        continue;
      if (k == "repairs") {
        for (auto r = it.value().begin(); r != it.value().end(); ++r) {
          const json& rep = r.value();
          const bool changed = rep.value("triangulated_polygons", 0) ||
                               rep.value("reoriented_faces", 0) ||
                               (rep.contains("filled_holes") && !rep["filled_holes"].empty());
          rows.emplace_back("repairs." + r.key(), changed ? json_scalar(rep) : "none needed");
        }
        continue;
      }
      flatten(it.value(), k, rows);
    }
    for (const auto& [k, v] : rows) s += html_escape(k + " = " + v) + "<br>";
    s += "</td><td class=\"n\">" + timing_of(d) + "</td></tr>\n";
  }
  return s + "</table>\n";
}

std::string mesh_summary(const std::string& label, const std::string& path, const LoadedMesh& m) {
  return "<tr><th>" + label + "</th><td>" + html_escape(path) + "</td><td class=\"n\">" +
         std::to_string(m.mesh.num_vertices()) + "</td><td class=\"n\">" +
         std::to_string(m.mesh.num_faces()) + "</td><td class=\"n\">" + num(bbox_diagonal(m.mesh)) +
         "</td><td>" + html_escape(m.report.changed() ? m.report.summary() : "none") +
         "</td></tr>\n";
}

// Writes one PNG into the report folder and returns its <img> tag.
struct ImageWriter {
  std::string dir;
  ReportResult* result;
  std::string put(const std::string& name, const Image& img, const std::string& alt) {
    write_png((fs::path(dir) / name).string(), img);
    result->images.push_back(name);
    log_verbose("wrote " + name + " (" + std::to_string(img.width) + "x" +
                std::to_string(img.height) + ")");
    return img_tag(name, img, alt);
  }
};

std::string stem_path(const std::string& obj) {
  fs::path p(obj);
  if (p.extension() == ".obj" || p.extension() == ".OBJ") p.replace_extension();
  return p.string();
}

}  // namespace

ReportResult run_report(const ReportOptions& o, const ReportFiles& f) {
  // --- usage checks -----------------------------------------------------------------------
  if (f.out_dir.empty()) throw UsageError("--out-dir is required");
  if (f.source_mesh.empty() || f.target_mesh.empty() || f.map.empty())
    throw UsageError("--source-mesh, --target-mesh and --map are required");
  const int skel_given = !f.source_skel.empty() + !f.target_skel.empty() + !f.match.empty();
  if (skel_given != 0 && skel_given != 3)
    throw UsageError("--source-skel, --target-skel and --match go together");
  if (f.embedding.empty() != f.partmap.empty())
    throw UsageError("--embedding and --partmap go together");
  if ((!f.export_obj.empty() || !f.export_target_obj.empty()) && f.partmap.empty())
    throw UsageError("--export-obj needs --embedding and --partmap (the target's disk atlas)");
  if (!(o.repeat > 0) || !std::isfinite(o.repeat)) throw UsageError("--repeat must be > 0");
  if (o.checker != "coded" && o.checker != "classic")
    throw UsageError("--checker must be coded or classic, not \"" + o.checker + "\"");
  if (o.panel_width < 32 || o.panel_height < 32 || o.disk_panel < 32)
    throw UsageError("panel sizes must be at least 32 pixels");
  if (o.supersample < 1 || o.supersample > 4) throw UsageError("--supersample must be in 1..4");
  if (o.texture_size < 64 || o.texture_size > 16384)
    throw UsageError("--texture-size must be in 64..16384");
  if (o.preview_subdivision < 1 || o.preview_subdivision > 16)
    throw UsageError("--preview-subdivision must be in 1..16");
  std::vector<View> views;
  try {
    views = parse_views(o.views);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--views: ") + e.what());
  }

  Stopwatch clock;
  Inputs in = load_inputs(f);
  const Mesh& S = in.source.mesh;
  const Mesh& T = in.target.mesh;
  log_verbose("inputs read in " + num(clock.seconds(), 3) + " s");
  std::error_code ec;
  fs::create_directories(f.out_dir, ec);
  if (!fs::is_directory(f.out_dir))
    throw std::runtime_error(f.out_dir + ": cannot create the output folder");

  ReportResult result;
  ImageWriter out{f.out_dir, &result};
  RenderOptions ro;
  ro.supersample = o.supersample;
  ro.margin = 0.04;
  const int pw = o.panel_width, ph = o.panel_height;
  std::string body;
  auto section = [&](const std::string& id, const std::string& title) {
    result.sections.push_back(id);
    body += "<h2 id=\"" + id + "\">" + html_escape(title) + "</h2>\n";
  };

  // --- overview ---------------------------------------------------------------------------
  section("summary", "Run");
  body +=
      "<table><tr><th></th><th>file</th><th>vertices</th><th>faces</th><th>bbox "
      "diagonal</th><th>repairs on load</th></tr>\n" +
      mesh_summary("source", f.source_mesh, in.source) +
      mesh_summary("target", f.target_mesh, in.target) + "</table>\n";
  if (!in.metrics.is_null()) {
    body += "<p>Coverage <b>" + json_scalar(in.metrics.value("coverage", json())) +
            "</b>, flipped fraction <b>" +
            json_scalar(in.metrics.value("flipped_fraction", json())) + "</b>";
    if (in.metrics.contains("ground_truth") && in.metrics["ground_truth"].contains("mean"))
      body += ", ground-truth error mean <b>" + json_scalar(in.metrics["ground_truth"]["mean"]) +
              "</b>";
    body += " (details in <a href=\"#metrics\">Metrics</a>).</p>\n";
  }

  // --- checkerboard transfer --------------------------------------------------------------
  const SolidChecker checker = make_solid_checker(T, o.repeat, o.checker == "coded");
  const Eigen::MatrixXd image = map_positions(in.map);
  {
    Stopwatch sw;
    const ShadedSoup ssoup = checker_soup(S, image, checker);
    const ShadedSoup tsoup = checker_soup(T, T.V, checker);
    result.checker_pieces_source = ssoup.triangles();
    result.checker_pieces_target = tsoup.triangles();
    const Image img = panel_grid(
        views, {"SOURCE", "TARGET"},
        [&](int c, const View& v) {
          RenderScene sc;
          sc.meshes.push_back(shade_soup(c == 0 ? ssoup : tsoup, v, ro));
          return sc;
        },
        pw, ph, ro);
    section("checker", "Checkerboard transfer");
    body +=
        "<p>The target carries a 3D solid checkerboard (cell side = target bounding-box "
        "diagonal / " +
        num(o.repeat) + " = " + num(checker.cell) +
        "); every point of the source is painted with the checker colour of its image on "
        "the target (the images of a triangle's corners are interpolated linearly and the "
        "triangle is cut along the cell planes, so the edges are exact). A good map shows "
        "the same cells on both shapes, continuous across the source, with cells of similar "
        "size and no mirrored or repeated patches (folds).";
    if (checker.coded)
      body += " Dark cells are tinted by their position along the target's longest axis (" +
              std::string(1, "XYZ"[checker.axis]) +
              ": red at the low end, through yellow, "
              "green and cyan to blue at the high end), so a cell landing in the wrong place "
              "is visible by its colour.";
    body += "</p>\n" + out.put("checker.png", img, "checkerboard transfer");
    log_verbose("checker figure in " + num(sw.seconds(), 3) + " s");
  }

  // --- flipped image triangles ------------------------------------------------------------
  {
    std::vector<char> degenerate;
    const std::vector<char> flipped = flipped_image_faces(S, T, in.map, &degenerate);
    Eigen::MatrixXd colours(S.num_faces(), 3);
    for (int t = 0; t < S.num_faces(); ++t) {
      const Vector3d c = degenerate[static_cast<size_t>(t)] ? kDegenerateBlack
                         : flipped[static_cast<size_t>(t)]  ? kFlipRed
                                                            : kSurfaceGrey;
      colours.row(t) = c.transpose();
      result.flipped_faces += flipped[static_cast<size_t>(t)];
      result.degenerate_faces += degenerate[static_cast<size_t>(t)];
    }
    const Image img = panel_grid(
        views, {"SOURCE", "SOURCE AT ITS IMAGE"},
        [&](int c, const View&) {
          RenderScene sc;
          RenderMesh m = plain_mesh(S);
          if (c == 1) m.V = image;
          m.face_colors = colours;
          sc.meshes.push_back(std::move(m));
          return sc;
        },
        pw, ph, ro);
    section("flips", "Flipped image triangles");
    body += "<p>" + swatch(kFlipRed) +
            " source triangles whose image is flipped against the "
            "target surface normal, " +
            swatch(kDegenerateBlack) +
            " zero-area images (report's own check: " + std::to_string(result.flipped_faces) +
            " flipped, " + std::to_string(result.degenerate_faces) + " degenerate of " +
            std::to_string(S.num_faces()) +
            " faces = " + num(100.0 * result.flipped_faces / std::max(1, S.num_faces()), 3) +
            "%). Right: the source connectivity drawn at the image positions (what "
            "source_on_target.ply shows).</p>\n" +
            out.put("flips.png", img, "flipped image triangles");
  }

  // --- skeletons --------------------------------------------------------------------------
  if (in.match) {
    const Image img = panel_grid(
        views, {"SOURCE", "TARGET"},
        [&](int c, const View&) {
          return c == 0 ? skeleton_scene(S, *in.sskel, *in.match, true)
                        : skeleton_scene(T, *in.tskel, *in.match, false);
        },
        pw, ph, ro);
    section("skeletons", "Skeletons and their correspondence");
    body +=
        "<p>Curve skeletons over the translucent meshes. Matched feature nodes carry the "
        "same number (the pair index) and colour on both shapes; white discs are feature "
        "nodes without a partner.</p>\n" +
        out.put("skeletons.png", img, "skeletons");
    body +=
        "<table><tr><th>pair</th><th>source node</th><th>target node</th><th>kind</th>"
        "<th>confidence</th><th>origin</th></tr>\n";
    for (size_t k = 0; k < in.match->pairs.size(); ++k) {
      const FeaturePair& p = in.match->pairs[k];
      body += "<tr><td>" + swatch(categorical_color(static_cast<int>(k))) + " " +
              std::to_string(k) + "</td><td class=\"n\">" + std::to_string(p.source) +
              "</td><td class=\"n\">" + std::to_string(p.target) + "</td><td>" +
              html_escape(p.kind) + "</td><td class=\"n\">" + num(p.confidence, 3) + "</td><td>" +
              html_escape(p.origin) + "</td></tr>\n";
    }
    body += "</table>\n";
    auto list = [](const std::vector<int>& v) {
      std::string s;
      for (int x : v) s += (s.empty() ? "" : ", ") + std::to_string(x);
      return s.empty() ? std::string("none") : s;
    };
    body += "<p>Unmatched source features: " + list(in.match->unmatched_source) +
            ". Unmatched target features: " + list(in.match->unmatched_target) + ".</p>\n";
  }

  // --- parts ------------------------------------------------------------------------------
  std::vector<int> source_face_part, target_face_part;
  if (in.seg) {
    source_face_part = face_parts(*in.seg, 0, S.num_faces());
    target_face_part = face_parts(*in.seg, 1, T.num_faces());
    const Image img = panel_grid(
        views, {"SOURCE", "TARGET"},
        [&](int c, const View&) {
          return c == 0 ? parts_scene(S, source_face_part) : parts_scene(T, target_face_part);
        },
        pw, ph, ro);
    section("parts", "Parts");
    body +=
        "<p>Corresponding parts in the same colour on both shapes (each face in the colour "
        "of the part whose core holds it; grey: no part).</p>\n" +
        out.put("parts.png", img, "parts");
    // Per-part table with the embedding and relaxation statistics.
    body +=
        "<table><tr><th>part</th><th>source faces (core / with overlap)</th><th>target "
        "faces</th><th>matching points</th>";
    if (in.emb)
      body +=
          "<th>embed: L2 stretch source / target</th><th>embed flips</th><th>relax: "
          "iterations, stop</th><th>mapping error initial &rarr; final</th><th>stretch "
          "initial &rarr; final</th><th>outside / on fans</th>";
    body += "</tr>\n";
    for (size_t i = 0; i < in.seg->parts.size(); ++i) {
      const Part& p = in.seg->parts[i];
      body += "<tr><td>" + swatch(categorical_color(p.id)) + " P" + std::to_string(p.id) +
              "</td><td class=\"n\">" + std::to_string(p.source.core_faces.size()) + " / " +
              std::to_string(p.source.faces.size()) + "</td><td class=\"n\">" +
              std::to_string(p.target.core_faces.size()) + " / " +
              std::to_string(p.target.faces.size()) + "</td><td class=\"n\">" +
              std::to_string(p.matching_points.size()) + "</td>";
      if (in.emb) {
        const EmbeddedPart* ep = nullptr;
        const PartMap* pm = nullptr;
        for (const auto& e : in.emb->parts)
          if (e.id == p.id) ep = &e;
        for (const auto& m : in.pmap->parts)
          if (m.id == p.id) pm = &m;
        if (ep)
          body += "<td class=\"n\">" + num(ep->source.stats.l2_stretch_final, 3) + " / " +
                  num(ep->target.stats.l2_stretch_final, 3) + "</td><td class=\"n\">" +
                  std::to_string(ep->source.stats.flipped) + " / " +
                  std::to_string(ep->target.stats.flipped) + "</td>";
        else
          body += "<td></td><td></td>";
        if (pm) {
          const PartMapStats& s = pm->stats;
          body += "<td>" + std::to_string(s.iterations) + ", " + html_escape(s.stop_reason) +
                  "</td><td class=\"n\">" + num(s.mapping_error_initial, 3) + " &rarr; " +
                  num(s.mapping_error_final, 3) + "</td><td class=\"n\">" +
                  num(s.stretch_initial, 3) + " &rarr; " + num(s.stretch_final, 3) +
                  "</td><td class=\"n\">" + std::to_string(s.outside_vertices) + " / " +
                  std::to_string(s.temporary_images) + "</td>";
        } else {
          body += "<td></td><td></td><td></td><td></td>";
        }
      }
      body += "</tr>\n";
    }
    body += "</table>\n";
  }

  // --- disks ------------------------------------------------------------------------------
  if (in.emb) {
    section("disks", "Part disks");
    body +=
        "<p>For every part pair, left to right: the target part's disk triangulation (the "
        "one the images are located in), the source part's initial mean-value embedding, "
        "the relaxed source disk, and the relaxed source triangles (coloured lines) drawn "
        "over the target disk (grey). " +
        swatch(kFlipRed) +
        " flipped triangles; grey fill: fan triangles closing a "
        "boundary loop; orange: matching points on the circle.</p>\n";
    Stopwatch sw;
    for (const EmbeddedPart& ep : in.emb->parts) {
      const PartMap* pm = nullptr;
      for (const auto& m : in.pmap->parts)
        if (m.id == ep.id) pm = &m;
      if (!pm) {
        body += "<p class=\"note\">part " + std::to_string(ep.id) +
                ": not in the relaxed part maps</p>\n";
        continue;
      }
      const DiskFigure d = disk_figure(ep, *pm, o, ro);
      body += "<h3>" + swatch(categorical_color(ep.id)) + " Part P" + std::to_string(ep.id) +
              "</h3>\n<p class=\"note\">source " + std::to_string(ep.source.uv.rows()) +
              " disk vertices, " + std::to_string(ep.source.faces.rows()) + " triangles; target " +
              std::to_string(pm->target_uv.rows()) + " vertices, " +
              std::to_string(pm->target_faces.rows()) +
              " triangles. Flipped disk triangles: "
              "target " +
              std::to_string(d.target_flipped) + ", source initial " +
              std::to_string(d.source_flipped_initial) + ", source relaxed " +
              std::to_string(d.source_flipped_relaxed) + ".</p>\n";
      body += out.put("disks_part" + std::to_string(ep.id) + ".png", d.image,
                      "disks of part " + std::to_string(ep.id));
    }
    log_verbose("disk figures in " + num(sw.seconds(), 3) + " s");
  }

  // --- ground-truth error heat map --------------------------------------------------------
  if (in.has_errors) {
    std::vector<double> finite;
    for (int i = 0; i < in.errors.size(); ++i)
      if (std::isfinite(in.errors[i])) finite.push_back(in.errors[i]);
    std::sort(finite.begin(), finite.end());
    const double hi =
        finite.empty() ? 1.0
                       : std::max(1e-12, finite[static_cast<size_t>(0.98 * (finite.size() - 1))]);
    const Eigen::MatrixXd colours = scalar_colors(in.errors, ColorMap::kTurbo, 0.0, hi);
    std::vector<Image> panels;
    for (const View& v : views) {
      RenderScene sc;
      RenderMesh m = plain_mesh(S);
      m.vertex_colors = colours;
      sc.meshes.push_back(std::move(m));
      panels.push_back(titled(render_view(sc, v, pw, ph, ro), "SOURCE - " + v.name));
    }
    const Image row = compose_grid(panels, 0, 6);
    // The colour bar right under the panels, centred (compose_grid would give it a cell as
    // tall as the panels).
    const Image bar = colour_bar(0.0, hi, ColorMap::kTurbo, "ERROR");
    Image img(std::max(row.width, bar.width), row.height + bar.height + 4);
    blit(img, row, (img.width - row.width) / 2, 0);
    blit(img, bar, (img.width - bar.width) / 2, row.height + 4);
    section("errors", "Ground-truth error");
    body += "<p>Per source vertex error, from " + html_escape(basename(f.ground_truth_errors));
    if (!in.errors_notes.empty()) {
      body += ":</p>\n<ul class=\"note\">\n";
      for (const std::string& line : in.errors_notes)
        body += "<li>" + html_escape(line) + "</li>\n";
      body += "</ul>\n<p>";
    } else {
      body += " (no description in the file). ";
    }
    body +=
        std::to_string(finite.size()) + " of " + std::to_string(in.errors.size()) +
        " source vertices have a value (grey: none). Colour scale (turbo) from 0 to the "
        "98th percentile " +
        num(hi) + " (higher values are clamped to dark red); mean " +
        num(finite.empty() ? 0.0
                           : std::accumulate(finite.begin(), finite.end(), 0.0) / finite.size()) +
        ", max " + num(finite.empty() ? 0.0 : finite.back()) + ".</p>\n" +
        out.put("errors.png", img, "ground-truth error heat map");
  }

  // --- metrics ----------------------------------------------------------------------------
  section("metrics", "Metrics");
  if (!in.metrics.is_null())
    body += "<p class=\"note\">From " + html_escape(basename(f.metrics)) + ".</p>\n" +
            metrics_html(in.metrics);
  else
    body +=
        "<p class=\"note\">No metrics file given (run <code>make -f Makefile.pipeline "
        "evaluate</code>).</p>\n";

  // --- texture atlas and export -----------------------------------------------------------
  if (in.pmap) {
    Stopwatch sw;
    const DiskAtlas atlas = build_disk_atlas(*in.pmap, T, checker, o.texture_size);
    std::map<int, int> chart_of_part;
    for (size_t c = 0; c < atlas.charts.size(); ++c)
      chart_of_part[atlas.charts[c].part] = static_cast<int>(c);
    auto preferred = [&](const std::vector<int>& face_part, int faces) {
      std::vector<int> pref(static_cast<size_t>(faces), -1);
      for (int t = 0; t < faces && t < static_cast<int>(face_part.size()); ++t) {
        auto it = chart_of_part.find(face_part[static_cast<size_t>(t)]);
        if (it != chart_of_part.end()) pref[static_cast<size_t>(t)] = it->second;
      }
      return pref;
    };
    const CornerUVs suv =
        source_corner_uvs(atlas, S, T, in.map, preferred(source_face_part, S.num_faces()));
    const CornerUVs tuv = target_corner_uvs(atlas, T, preferred(target_face_part, T.num_faces()));
    result.unmapped_uv_faces = suv.unmapped;
    result.approximated_uv_faces = suv.approximated;
    auto preview = [&](const Mesh& mesh, const CornerUVs& uv) {
      return subdivided_soup(mesh, o.preview_subdivision, [&](int face, const Vector3d& b) {
        const Vector2d t = b[0] * uv.uv.row(3 * face).transpose() +
                           b[1] * uv.uv.row(3 * face + 1).transpose() +
                           b[2] * uv.uv.row(3 * face + 2).transpose();
        return sample_texture(atlas.texture, t);
      });
    };
    const ShadedSoup sprev = preview(S, suv);
    const ShadedSoup tprev = preview(T, tuv);
    const Image img = panel_grid(
        views, {"SOURCE TEXTURED", "TARGET TEXTURED"},
        [&](int c, const View& v) {
          RenderScene sc;
          sc.meshes.push_back(shade_soup(c == 0 ? sprev : tprev, v, ro));
          return sc;
        },
        pw, ph, ro);
    section("texture", "Texture export");
    body +=
        "<p>The target parts' disks (from the relaxed part maps) packed into a texture atlas "
        "with the same solid checker baked in; the target's texture coordinates come from its "
        "charts, the source's per-corner coordinates are pulled back through the map (chart "
        "coordinates of each corner's image, all three corners of a face in one chart). "
        "Below: both meshes rendered with those coordinates and the atlas (texture "
        "looked up per sub-triangle), which is what the exported OBJ shows in MeshLab or "
        "Blender. Source faces whose three corner images lie in no single chart: " +
        std::to_string(suv.approximated) + " of " + std::to_string(S.num_faces()) +
        " (they use the chart holding most of them, the other corners snapped to its "
        "nearest vertex, so their texture is approximate); in no chart at all: " +
        std::to_string(suv.unmapped) +
        " (neutral grey); target faces in no chart: " + std::to_string(tuv.unmapped) +
        ". Chart borders are texture seams (the colours agree, the coordinates jump), and "
        "the overlap bands between parts are covered by two charts of which each face "
        "uses one.</p>\n";
    body += out.put("texture_preview.png", img, "textured meshes");
    body += "<p>The atlas (one disk per target part, in part order, row by row):</p>\n" +
            out.put("atlas.png", atlas.texture, "texture atlas");
    auto export_mesh = [&](const std::string& obj, const Mesh& mesh, const CornerUVs& uv,
                           const std::string& what) {
      const std::string stem = stem_path(obj);
      const std::string mtl = stem + ".mtl", png = stem + ".png";
      write_png(png, atlas.texture);
      write_file_atomic(mtl, textured_mtl_text("xparam_checker", basename(png)));
      write_file_atomic(
          obj, textured_obj_text(mesh, uv, basename(mtl), "xparam_checker",
                                 "xparam-report " + std::string(xparam_version()) + ": " + what));
      result.exported.insert(result.exported.end(), {obj, mtl, png});
      std::error_code e2;
      const fs::path rel = fs::relative(fs::absolute(obj), fs::absolute(f.out_dir), e2);
      body += "<p>Exported " + html_escape(what) + ": <a href=\"" +
              html_escape(e2 ? fs::absolute(obj).string() : rel.generic_string()) + "\">" +
              html_escape(basename(obj)) + "</a> (+ " + html_escape(basename(mtl)) + ", " +
              html_escape(basename(png)) + ").</p>\n";
    };
    if (!f.export_obj.empty())
      export_mesh(f.export_obj, S, suv,
                  "source mesh with texture coordinates pulled back from the target");
    if (!f.export_target_obj.empty())
      export_mesh(f.export_target_obj, T, tuv, "target mesh with its part-disk atlas coordinates");
    log_verbose("atlas, preview and export in " + num(sw.seconds(), 3) + " s");
  }

  // --- stages -----------------------------------------------------------------------------
  section("stages", "Stages: tools, parameters, inputs, wall times");
  {
    double total = 0.0;
    int timed = 0;
    for (const StageDoc& d : in.stages)
      if (!std::isnan(d.seconds)) {
        total += d.seconds;
        ++timed;
      }
    body +=
        "<p class=\"note\">From the provenance block of every intermediate given to the report. "
        "The documents hold no timings (they are byte-identical across runs); the wall time of "
        "the stage that wrote each file comes from ";
    if (f.timings_dir.empty())
      body +=
          "a timings folder, none given here (<code>--timings-dir</code>; "
          "<code>make -f Makefile.pipeline report</code> passes "
          "<code>OUT/.timings</code>), so every entry is &mdash;.";
    else
      body += "<code>" + html_escape(f.timings_dir) +
              "/&lt;stage&gt;.txt</code> (written by Makefile.pipeline when the stage last ran; "
              "&mdash;: not recorded, e.g. the stage was run by hand). " +
              std::to_string(timed) + " of " + std::to_string(in.stages.size()) +
              " stages timed, " + num(total, 5) + " s in total.";
    body += "</p>\n" + stages_html(in.stages);
  }
  body += "<p class=\"note\">Report parameters: " + html_escape(json(o).dump()) + "; xparam " +
          html_escape(xparam_version()) + ".</p>\n";

  // --- page -------------------------------------------------------------------------------
  std::string nav = "<nav>";
  for (const auto& s : result.sections) nav += "<a href=\"#" + s + "\">" + s + "</a>";
  nav += "</nav>\n";
  const std::string title =
      "xparam report: " + html_escape(fs::path(f.source_mesh).stem().string()) + " &rarr; " +
      html_escape(fs::path(f.target_mesh).stem().string());
  const std::string page =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<title>" +
      title + "</title>\n<style>\n" + kStyle + "</style>\n</head>\n<body>\n<h1>" + title +
      "</h1>\n" + nav + body + "</body>\n</html>\n";
  result.index_html = (fs::path(f.out_dir) / "index.html").string();
  write_file_atomic(result.index_html, page);
  log_info("wrote " + result.index_html + " with " + std::to_string(result.images.size()) +
           " images in " + num(clock.seconds(), 3) + " s");
  return result;
}

}  // namespace xparam
