#include "common/map_io.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "common/aabb_tree.h"
#include "common/errors.h"

namespace xparam {
namespace {

constexpr double kBarySumTolerance = 1e-5;

// Reads element i of `arr` (an array of 3 finite numbers) from field `field` of `path`.
Eigen::Vector3d read_triple(const json& arr, size_t i, const std::string& path,
                            const std::string& field) {
  const json& e = arr[i];
  const std::string where = field + "[" + std::to_string(i) + "]";
  if (!e.is_array() || e.size() != 3)
    throw InvalidInputError(path, where + " must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (size_t k = 0; k < 3; ++k) {
    if (!e[k].is_number()) throw InvalidInputError(path, where + " must be an array of 3 numbers");
    v[static_cast<int>(k)] = e[k].get<double>();
  }
  if (!v.allFinite()) throw InvalidInputError(path, where + " is not finite");
  return v;
}

void check_length(const json& arr, const std::string& path, const std::string& field, int n) {
  if (static_cast<long long>(arr.size()) != n)
    throw InvalidInputError(path, "field \"" + field + "\" has " + std::to_string(arr.size()) +
                                      " entries, expected " + std::to_string(n) +
                                      " (one per source mesh vertex)");
}

json map_document(const SurfaceMap& map, int target_faces, const json& provenance,
                  const std::vector<char>& reversed);
SurfaceMap read_map_document(const json& doc, const std::string& path, int source_vertices,
                             const Mesh& target, bool allow_missing,
                             const std::vector<char>& reversed);

}  // namespace

Eigen::Vector3d file_corner_order(const Eigen::Vector3d& bary, int face,
                                  const std::vector<char>& reversed_faces) {
  if (face < 0 || static_cast<size_t>(face) >= reversed_faces.size() ||
      !reversed_faces[static_cast<size_t>(face)])
    return bary;
  return Eigen::Vector3d(bary[0], bary[2], bary[1]);
}

Eigen::Vector3d surface_point_position(const Mesh& target, int face, const Eigen::Vector3d& bary) {
  return bary[0] * target.V.row(target.F(face, 0)).transpose() +
         bary[1] * target.V.row(target.F(face, 1)).transpose() +
         bary[2] * target.V.row(target.F(face, 2)).transpose();
}

json surface_map_to_json(const SurfaceMap& map, int target_faces, const json& provenance) {
  return map_document(map, target_faces, provenance, {});
}

json surface_map_to_json(const SurfaceMap& map, const LoadedMesh& target, const json& provenance) {
  return map_document(map, target.mesh.num_faces(), provenance, target.reversed_faces);
}

SurfaceMap surface_map_from_json(const json& doc, const std::string& path, int source_vertices,
                                 const Mesh& target, bool allow_missing) {
  return read_map_document(doc, path, source_vertices, target, allow_missing, {});
}

SurfaceMap surface_map_from_json(const json& doc, const std::string& path, int source_vertices,
                                 const LoadedMesh& target, bool allow_missing) {
  return read_map_document(doc, path, source_vertices, target.mesh, allow_missing,
                           target.reversed_faces);
}

namespace {

json map_document(const SurfaceMap& map, int target_faces, const json& provenance,
                  const std::vector<char>& reversed) {
  json faces = json::array(), bary = json::array(), pos = json::array();
  for (int i = 0; i < map.size(); ++i) {
    const size_t s = static_cast<size_t>(i);
    faces.push_back(map.target_face[s]);
    const Eigen::Vector3d b = file_corner_order(map.bary[s], map.target_face[s], reversed);
    bary.push_back({b[0], b[1], b[2]});
    pos.push_back({map.position[s][0], map.position[s][1], map.position[s][2]});
  }
  return {{"schema", schema_tag("map", kMapSchemaMajor)},
          {"source_vertices", map.size()},
          {"target_faces", target_faces},
          {"target_face", std::move(faces)},
          {"bary", std::move(bary)},
          {"position", std::move(pos)},
          {"provenance", provenance}};
}

SurfaceMap read_map_document(const json& doc, const std::string& path, int source_vertices,
                             const Mesh& target, bool allow_missing,
                             const std::vector<char>& reversed) {
  const int nf = target.num_faces();
  auto count = doc.find("source_vertices");
  if (count != doc.end() &&
      (!count->is_number_integer() || count->get<long long>() != source_vertices))
    throw InvalidInputError(path, "was made for a source mesh with " + count->dump() +
                                      " vertices, but the source mesh has " +
                                      std::to_string(source_vertices));
  count = doc.find("target_faces");
  if (count != doc.end() && (!count->is_number_integer() || count->get<long long>() != nf))
    throw InvalidInputError(path, "was made for a target mesh with " + count->dump() +
                                      " faces, but the target mesh has " + std::to_string(nf));
  const bool has_face = doc.contains("target_face"), has_bary = doc.contains("bary");
  const bool has_pos = doc.contains("position");
  if (has_face != has_bary)
    throw InvalidInputError(path, "fields \"target_face\" and \"bary\" must be given together");
  if (!has_face && !has_pos)
    throw InvalidInputError(path, "needs \"target_face\" and \"bary\", or \"position\"");
  const size_t n = static_cast<size_t>(source_vertices);
  SurfaceMap map;
  map.target_face.assign(n, -1);
  map.bary.assign(n, Eigen::Vector3d::Zero());
  map.position.assign(n, Eigen::Vector3d::Zero());
  std::vector<char> missing(n, 0);
  if (has_face) {
    const json& faces = require_array(doc, path, "target_face");
    const json& bary = require_array(doc, path, "bary");
    check_length(faces, path, "target_face", source_vertices);
    check_length(bary, path, "bary", source_vertices);
    for (size_t i = 0; i < n; ++i) {
      const json& f = faces[i];
      const std::string where = "target_face[" + std::to_string(i) + "]";
      if (!f.is_number_integer()) throw InvalidInputError(path, where + " must be an integer");
      const long long fi = f.get<long long>();
      if (fi == -1 && allow_missing) {
        missing[i] = 1;
        continue;
      }
      if (fi < 0 || fi >= nf)
        throw InvalidInputError(path, where + " = " + std::to_string(fi) +
                                          " is out of range (the target mesh has " +
                                          std::to_string(nf) + " faces)");
      map.target_face[i] = static_cast<int>(fi);
      map.bary[i] =
          file_corner_order(read_triple(bary, i, path, "bary"), map.target_face[i], reversed);
      const double sum = map.bary[i].sum();
      if (std::abs(sum - 1.0) > kBarySumTolerance)
        throw InvalidInputError(
            path, "bary[" + std::to_string(i) + "] sums to " + std::to_string(sum) + ", not 1");
      map.position[i] = surface_point_position(target, map.target_face[i], map.bary[i]);
    }
  }
  if (has_pos) {
    const json& pos = require_array(doc, path, "position");
    check_length(pos, path, "position", source_vertices);
    Eigen::MatrixXd P(source_vertices, 3);
    for (size_t i = 0; i < n; ++i) {
      if (has_face && missing[i]) {
        P.row(static_cast<int>(i)).setZero();
        continue;
      }
      map.position[i] = read_triple(pos, i, path, "position");
      P.row(static_cast<int>(i)) = map.position[i].transpose();
    }
    if (!has_face) {
      const AabbTree tree(target);
      const std::vector<ClosestPoint> cp = tree.closest_points(P);
      for (size_t i = 0; i < n; ++i) {
        map.target_face[i] = cp[i].face;
        map.bary[i] = cp[i].bary;
      }
    }
  }
  return map;
}

}  // namespace

SurfaceMap vertex_map_to_surface_map(const std::vector<int>& target_vertex, const Mesh& target) {
  const int nv = target.num_vertices();
  std::vector<int> face_of(static_cast<size_t>(nv), -1), corner_of(static_cast<size_t>(nv), -1);
  for (int f = target.num_faces() - 1; f >= 0; --f)
    for (int k = 0; k < 3; ++k) {
      face_of[static_cast<size_t>(target.F(f, k))] = f;
      corner_of[static_cast<size_t>(target.F(f, k))] = k;
    }
  SurfaceMap map;
  const size_t n = target_vertex.size();
  map.target_face.assign(n, -1);
  map.bary.assign(n, Eigen::Vector3d::Zero());
  map.position.assign(n, Eigen::Vector3d::Zero());
  for (size_t i = 0; i < n; ++i) {
    const int v = target_vertex[i];
    if (v < 0) continue;
    if (v >= nv || face_of[static_cast<size_t>(v)] < 0)
      throw AlgorithmError("vertex_map_to_surface_map: target vertex " + std::to_string(v) +
                           " out of range or in no face");
    map.target_face[i] = face_of[static_cast<size_t>(v)];
    map.bary[i] = Eigen::Vector3d::Unit(corner_of[static_cast<size_t>(v)]);
    map.position[i] = target.V.row(v).transpose();
  }
  return map;
}

SurfaceMap identity_surface_map(int source_vertices, int identical_vertices, const Mesh& target) {
  std::vector<int> tv(static_cast<size_t>(source_vertices), -1);
  const int m = std::min({source_vertices, identical_vertices, target.num_vertices()});
  for (int i = 0; i < m; ++i) tv[static_cast<size_t>(i)] = i;
  return vertex_map_to_surface_map(tv, target);
}

}  // namespace xparam
