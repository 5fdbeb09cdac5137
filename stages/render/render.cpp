#include "stages/render/render.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "common/errors.h"

namespace xparam {
namespace {

const Eigen::Vector3d kSkeletonColor(0.12, 0.12, 0.14);
const Eigen::Vector3d kTerminalColor(0.95, 0.45, 0.05);
const Eigen::Vector3d kJunctionColor(0.10, 0.35, 0.95);

int node_id(const json& v, const std::string& path, const std::string& where) {
  if (!v.is_number_integer())
    throw InvalidInputError(path, where + ": expected an integer node id");
  return v.get<int>();
}

}  // namespace

SkeletonGraph skeleton_graph_from_json(const json& doc, const std::string& path) {
  SkeletonGraph g;
  const json& nodes = require_array(doc, path, "nodes");
  std::map<int, int> row_of;
  g.positions.resize(static_cast<Eigen::Index>(nodes.size()), 3);
  for (size_t i = 0; i < nodes.size(); ++i) {
    const std::string where = "nodes[" + std::to_string(i) + "]";
    const json& n = nodes[i];
    if (!n.is_object()) throw InvalidInputError(path, where + ": expected an object");
    if (!n.contains("id")) throw InvalidInputError(path, where + ": missing \"id\"");
    const int id = node_id(n["id"], path, where + ".id");
    if (!row_of.emplace(id, static_cast<int>(i)).second)
      throw InvalidInputError(path, where + ": duplicate node id " + std::to_string(id));
    g.ids.push_back(id);
    if (!n.contains("position") || !n["position"].is_array() || n["position"].size() != 3)
      throw InvalidInputError(path, where + ".position: expected [x, y, z]");
    for (int k = 0; k < 3; ++k) {
      const json& c = n["position"][static_cast<size_t>(k)];
      if (!c.is_number() || !std::isfinite(c.get<double>()))
        throw InvalidInputError(path, where + ".position: expected three finite numbers");
      g.positions(static_cast<Eigen::Index>(i), k) = c.get<double>();
    }
  }
  auto row = [&](const json& v, const std::string& where) {
    const int id = node_id(v, path, where);
    auto it = row_of.find(id);
    if (it == row_of.end())
      throw InvalidInputError(path, where + ": unknown node id " + std::to_string(id));
    return it->second;
  };
  const json& edges = require_array(doc, path, "edges");
  g.edges.resize(static_cast<Eigen::Index>(edges.size()), 2);
  std::vector<int> degree(nodes.size(), 0);
  for (size_t e = 0; e < edges.size(); ++e) {
    const std::string where = "edges[" + std::to_string(e) + "]";
    if (!edges[e].is_array() || edges[e].size() != 2)
      throw InvalidInputError(path, where + ": expected [a, b]");
    for (int k = 0; k < 2; ++k) {
      const int r = row(edges[e][static_cast<size_t>(k)], where);
      g.edges(static_cast<Eigen::Index>(e), k) = r;
      ++degree[static_cast<size_t>(r)];
    }
  }
  auto feature_list = [&](const std::string& field, bool terminal) {
    std::vector<int> rows;
    if (doc.contains(field)) {
      const json& a = require_array(doc, path, field);
      for (size_t i = 0; i < a.size(); ++i)
        rows.push_back(row(a[i], field + "[" + std::to_string(i) + "]"));
    } else {
      for (size_t r = 0; r < degree.size(); ++r)
        if (terminal ? degree[r] == 1 : degree[r] >= 3) rows.push_back(static_cast<int>(r));
    }
    return rows;
  };
  g.terminals = feature_list("terminals", true);
  g.junctions = feature_list("junctions", false);
  return g;
}

Eigen::MatrixXd match_vertex_colors(const std::vector<Eigen::Vector3d>& colors, const Mesh& mesh,
                                    int file_vertices, const std::string& path) {
  const int nv = mesh.num_vertices();
  const int nc = static_cast<int>(colors.size());
  if (nc != nv && nc != file_vertices)
    throw InvalidInputError(path, "has " + std::to_string(nc) + " vertex colours, the mesh has " +
                                      std::to_string(nv) + " vertices");
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(nv, 3);
  for (int i = 0; i < std::min(nc, nv); ++i) c.row(i) = colors[static_cast<size_t>(i)].transpose();
  if (nc < nv) {  // appended hole-filling vertices: mean of their coloured neighbours
    std::vector<int> count(static_cast<size_t>(nv), 0);
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int j = 0; j < 3; ++j) {
        const int v = mesh.F(f, j);
        if (v < nc) continue;
        for (int k = 0; k < 3; ++k) {
          const int u = mesh.F(f, k);
          if (u >= nc) continue;
          c.row(v) += c.row(u);
          ++count[static_cast<size_t>(v)];
        }
      }
    for (int v = nc; v < nv; ++v)
      c.row(v) = count[static_cast<size_t>(v)] > 0
                     ? Eigen::RowVector3d(c.row(v) / count[static_cast<size_t>(v)])
                     : Eigen::RowVector3d(0.6, 0.6, 0.6);
  }
  return c;
}

RenderOptions render_options_for(const RenderStageOptions& o) {
  RenderOptions r;
  r.width = o.width;
  r.height = o.height;
  r.views = parse_views(o.views);
  r.supersample = o.supersample;
  r.view_titles = o.titles && r.views.size() > 1;
  return r;
}

RenderScene build_render_scene(const RenderStageOptions& o, const RenderInputs& in) {
  RenderScene scene;
  RenderMesh m;
  m.V = in.mesh.V;
  m.F = in.mesh.F;
  if (in.vertex_colors.rows() == in.mesh.V.rows() && in.vertex_colors.rows() > 0)
    m.vertex_colors = in.vertex_colors;
  m.alpha = o.alpha >= 0 ? std::min(1.0, o.alpha) : (in.skeleton ? 0.35 : 1.0);
  scene.meshes.push_back(std::move(m));
  if (!in.skeleton) return scene;

  const SkeletonGraph& g = *in.skeleton;
  RenderLines lines;
  lines.P = g.positions;
  lines.E = g.edges;
  lines.color = kSkeletonColor;
  lines.width = 2.5;
  lines.on_top = true;
  scene.lines.push_back(std::move(lines));

  RenderPoints nodes;
  nodes.P = g.positions;
  nodes.color = kSkeletonColor;
  nodes.radius = 2.0;
  nodes.outline = 0;
  scene.points.push_back(std::move(nodes));

  auto feature_points = [&](const std::vector<int>& rows, const Eigen::Vector3d& color) {
    RenderPoints p;
    p.P.resize(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t i = 0; i < rows.size(); ++i)
      p.P.row(static_cast<Eigen::Index>(i)) = g.positions.row(rows[i]);
    p.color = color;
    p.radius = 5.0;
    p.outline = 1.2;
    return p;
  };
  scene.points.push_back(feature_points(g.junctions, kJunctionColor));
  scene.points.push_back(feature_points(g.terminals, kTerminalColor));

  if (o.labels) {
    std::vector<int> rows = g.terminals;
    rows.insert(rows.end(), g.junctions.begin(), g.junctions.end());
    std::sort(rows.begin(), rows.end());
    rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
    for (int r : rows) {
      RenderLabel l;
      l.position = g.positions.row(r).transpose();
      l.text = std::to_string(g.ids[static_cast<size_t>(r)]);
      l.offset = Eigen::Vector2d(6, 5);
      scene.labels.push_back(std::move(l));
    }
  }
  return scene;
}

Image run_render(const RenderStageOptions& options, const RenderInputs& inputs) {
  return render_views(build_render_scene(options, inputs), render_options_for(options));
}

}  // namespace xparam
