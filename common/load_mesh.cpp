#include "common/load_mesh.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>
#include <sstream>

#include "common/errors.h"
#include "common/log.h"
#include "common/sha256.h"
#include "common/vertex_faces.h"

namespace xparam {
namespace {

using Tri = std::array<int, 3>;

uint64_t edge_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

// The face across every face side: across[3 f + k] is the other face on edge (t[k], t[k+1])
// of face f, -1 on a boundary edge. Throws if an edge is shared by 3 or more faces, naming the
// first face side (in face order) that makes an edge's third use, as a scan in face order would.
// Sorting the face sides by edge replaces a hash map (with the other sorted passes below,
// loading tosca horse0 went from 0.14-0.16 s to 0.07-0.10 s).
std::vector<int> faces_across_edges(const std::vector<Tri>& tris, const std::string& name,
                                    size_t* edge_count) {
  const size_t n = tris.size() * 3;
  std::vector<std::pair<uint64_t, int>> sides(n);  // (edge key, 3 f + k)
  for (size_t f = 0; f < tris.size(); ++f)
    for (int k = 0; k < 3; ++k)
      sides[3 * f + static_cast<size_t>(k)] = {edge_key(tris[f][k], tris[f][(k + 1) % 3]),
                                               static_cast<int>(3 * f) + k};
  std::sort(sides.begin(), sides.end());
  std::vector<int> across(n, -1);
  int worst = -1;  // the earliest face side that is an edge's third use
  size_t edges = 0;
  for (size_t i = 0; i < n;) {
    size_t j = i + 1;
    while (j < n && sides[j].first == sides[i].first) ++j;
    ++edges;
    if (j - i == 2) {
      across[static_cast<size_t>(sides[i].second)] = sides[i + 1].second / 3;
      across[static_cast<size_t>(sides[i + 1].second)] = sides[i].second / 3;
    } else if (j - i >= 3) {
      if (worst < 0 || sides[i + 2].second < worst) worst = sides[i + 2].second;
    }
    i = j;
  }
  if (worst >= 0) {
    const Tri& t = tris[static_cast<size_t>(worst / 3)];
    const int k = worst % 3;
    throw InvalidInputError(name, "non-manifold edge (" + std::to_string(t[k]) + ", " +
                                      std::to_string(t[(k + 1) % 3]) +
                                      ") is shared by 3 or more faces");
  }
  if (edge_count) *edge_count = edges;
  return across;
}

// True if face f traverses the directed edge a->b.
bool has_directed(const Tri& t, int a, int b) {
  for (int k = 0; k < 3; ++k)
    if (t[k] == a && t[(k + 1) % 3] == b) return true;
  return false;
}

std::string join_ints(const std::vector<int>& v, size_t max_items = 8) {
  std::ostringstream os;
  for (size_t i = 0; i < v.size() && i < max_items; ++i) os << (i ? ", " : "") << v[i];
  if (v.size() > max_items) os << ", ...";
  return os.str();
}

}  // namespace

json MeshRepairReport::to_json() const {
  return {{"file_vertices", file_vertices},   {"file_faces", file_faces},
          {"triangulated_polygons", triangulated_polygons},
          {"reoriented_faces", reoriented_faces},
          {"filled_holes", filled_holes},     {"appended_vertices", appended_vertices},
          {"appended_faces", appended_faces}, {"zero_area_faces", zero_area_faces},
          {"genus", genus}};
}

std::string MeshRepairReport::summary() const {
  std::vector<std::string> parts;
  if (triangulated_polygons)
    parts.push_back("triangulated " + std::to_string(triangulated_polygons) + " polygons");
  if (reoriented_faces) parts.push_back("re-oriented " + std::to_string(reoriented_faces) + " faces");
  if (!filled_holes.empty())
    parts.push_back("filled " + std::to_string(filled_holes.size()) + " holes (" +
                    join_ints(filled_holes) + " edges) with " + std::to_string(appended_vertices) +
                    " appended vertices");
  if (zero_area_faces) parts.push_back(std::to_string(zero_area_faces) + " zero-area faces kept");
  std::string s;
  for (size_t i = 0; i < parts.size(); ++i) s += (i ? "; " : "") + parts[i];
  return s.empty() ? "no repairs" : s;
}

LoadedMesh validate_and_repair(const RawMesh& raw, const std::string& name,
                               const MeshLoadOptions& opt) {
  LoadedMesh out;
  out.path = name;
  MeshRepairReport& rep = out.report;
  const int nv = static_cast<int>(raw.points.size());
  rep.file_vertices = nv;
  rep.file_faces = static_cast<int>(raw.faces.size());
  if (nv == 0) throw InvalidInputError(name, "contains no vertices");
  if (raw.faces.empty()) throw InvalidInputError(name, "contains no faces");
  for (int i = 0; i < nv; ++i)
    if (!raw.points[static_cast<size_t>(i)].allFinite())
      throw InvalidInputError(name, "vertex " + std::to_string(i) +
                                        " has a non-finite coordinate (NaN or infinity)");

  // Faces: range, size, repeated corners; triangulate polygons as fans.
  std::vector<Tri> tris;
  tris.reserve(raw.faces.size());
  for (size_t f = 0; f < raw.faces.size(); ++f) {
    const auto& face = raw.faces[f];
    if (face.size() < 3)
      throw InvalidInputError(name, "face " + std::to_string(f) + " has " +
                                        std::to_string(face.size()) + " corners (need 3)");
    for (int v : face)
      if (v < 0 || v >= nv)
        throw InvalidInputError(name, "face " + std::to_string(f) + " references vertex " +
                                          std::to_string(v) + ", out of range 0.." +
                                          std::to_string(nv - 1));
    bool repeated = false;
    if (face.size() == 3) {
      repeated = face[0] == face[1] || face[1] == face[2] || face[0] == face[2];
    } else {
      std::vector<int> sorted(face);
      std::sort(sorted.begin(), sorted.end());
      repeated = std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end();
    }
    if (repeated)
      throw InvalidInputError(name, "face " + std::to_string(f) +
                                        " is degenerate (uses a vertex twice)");
    if (face.size() > 3) {
      if (!opt.triangulate)
        throw InvalidInputError(name, "face " + std::to_string(f) + " has " +
                                          std::to_string(face.size()) +
                                          " corners; only triangles are accepted");
      ++rep.triangulated_polygons;
      for (size_t k = 1; k + 1 < face.size(); ++k) tris.push_back({face[0], face[k], face[k + 1]});
    } else {
      tris.push_back({face[0], face[1], face[2]});
    }
  }
  // Duplicate faces (same vertex set): the first face (in order) whose set an earlier face has.
  {
    std::vector<std::pair<Tri, int>> keyed(tris.size());
    for (size_t f = 0; f < tris.size(); ++f) {
      Tri t = tris[f];
      std::sort(t.begin(), t.end());
      keyed[f] = {t, static_cast<int>(f)};
    }
    std::sort(keyed.begin(), keyed.end());
    int first = -1, second = -1;
    for (size_t r = 0; r < keyed.size();) {
      size_t e = r + 1;
      while (e < keyed.size() && keyed[e].first == keyed[r].first) ++e;
      // A run of equal sets, sorted by face: its second face is the first to repeat it.
      if (e - r >= 2 && (second < 0 || keyed[r + 1].second < second)) {
        first = keyed[r].second;
        second = keyed[r + 1].second;
      }
      r = e;
    }
    if (second >= 0)
      throw InvalidInputError(name, "faces " + std::to_string(first) + " and " +
                                        std::to_string(second) + " are duplicates");
  }
  // Unreferenced vertices.
  {
    std::vector<char> used(static_cast<size_t>(nv), 0);
    for (const auto& t : tris)
      for (int v : t) used[static_cast<size_t>(v)] = 1;
    std::vector<int> unused;
    for (int i = 0; i < nv; ++i)
      if (!used[static_cast<size_t>(i)]) unused.push_back(i);
    if (!unused.empty())
      throw InvalidInputError(name, std::to_string(unused.size()) +
                                        " unreferenced vertices (first: " + join_ints(unused, 4) +
                                        ")");
  }
  size_t edge_count = 0;
  std::vector<int> across = faces_across_edges(tris, name, &edge_count);

  // Non-manifold vertices: the faces around a vertex must form one fan.
  {
    // The faces around every vertex (ascending faces; the corners are in range by now).
    Eigen::MatrixXi T(static_cast<Eigen::Index>(tris.size()), 3);
    for (size_t f = 0; f < tris.size(); ++f)
      T.row(static_cast<Eigen::Index>(f)) << tris[f][0], tris[f][1], tris[f][2];
    const VertexFaces vf(T, nv);
    std::vector<std::pair<int, int>> others;
    std::vector<int> parent;
    for (int v = 0; v < nv; ++v) {
      const int* fs = vf.face.data() + vf.offset[static_cast<size_t>(v)];
      const size_t deg = static_cast<size_t>(vf.offset[static_cast<size_t>(v) + 1] -
                                             vf.offset[static_cast<size_t>(v)]);
      // Union faces that share an edge through v, i.e. another common vertex besides v
      // (faces are distinct and non-degenerate by now): linear in the degree of v, so a vertex
      // in thousands of faces does not cost millions of comparisons.
      parent.resize(deg);
      std::iota(parent.begin(), parent.end(), 0);
      auto find = [&](int x) {
        while (parent[static_cast<size_t>(x)] != x) {
          parent[static_cast<size_t>(x)] =
              parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
          x = parent[static_cast<size_t>(x)];
        }
        return x;
      };
      others.clear();  // (other vertex, local face index), sorted: equal neighbours adjacent
      for (size_t i = 0; i < deg; ++i)
        for (int x : tris[static_cast<size_t>(fs[i])])
          if (x != v) others.emplace_back(x, static_cast<int>(i));
      std::sort(others.begin(), others.end());
      for (size_t k = 1; k < others.size(); ++k)
        if (others[k].first == others[k - 1].first)
          parent[static_cast<size_t>(find(others[k].second))] = find(others[k - 1].second);
      int roots = 0;
      for (size_t i = 0; i < deg; ++i)
        if (find(static_cast<int>(i)) == static_cast<int>(i)) ++roots;
      if (roots > 1)
        throw InvalidInputError(name, "non-manifold vertex " + std::to_string(v) + " (" +
                                          std::to_string(roots) + " separate face fans meet there)");
    }
  }

  // Connected components over faces (edge adjacency).
  const int nf = static_cast<int>(tris.size());
  std::vector<int> comp(static_cast<size_t>(nf), -1);
  int ncomp = 0;
  std::vector<char> flipped(static_cast<size_t>(nf), 0);
  for (int seed = 0; seed < nf; ++seed) {
    if (comp[static_cast<size_t>(seed)] >= 0) continue;
    std::queue<int> q;
    q.push(seed);
    comp[static_cast<size_t>(seed)] = ncomp;
    while (!q.empty()) {
      int f = q.front();
      q.pop();
      const Tri& t = tris[static_cast<size_t>(f)];
      for (int k = 0; k < 3; ++k) {
        int a = t[k], b = t[(k + 1) % 3];
        const int g = across[static_cast<size_t>(3 * f + k)];
        if (g < 0) continue;
        // Consistent when g traverses b->a.
        bool consistent = has_directed(tris[static_cast<size_t>(g)], b, a);
        if (comp[static_cast<size_t>(g)] < 0) {
          comp[static_cast<size_t>(g)] = ncomp;
          if (!consistent) {
            if (!opt.repair_orientation)
              throw InvalidInputError(name, "faces " + std::to_string(f) + " and " +
                                                std::to_string(g) +
                                                " are wound inconsistently");
            std::swap(tris[static_cast<size_t>(g)][1], tris[static_cast<size_t>(g)][2]);
            // Its sides (0 1, 1 2, 2 0) are now (0 2, 2 1, 1 0): sides 0 and 2 trade places.
            std::swap(across[3 * static_cast<size_t>(g)], across[3 * static_cast<size_t>(g) + 2]);
            flipped[static_cast<size_t>(g)] ^= 1;
          }
          q.push(g);
        } else if (!consistent) {
          throw InvalidInputError(name, "surface is not orientable (faces " + std::to_string(f) +
                                            " and " + std::to_string(g) + ")");
        }
      }
    }
    ++ncomp;
  }
  if (ncomp > 1 && opt.require_single_component) {
    std::vector<int> sizes(static_cast<size_t>(ncomp), 0);
    for (int c : comp) ++sizes[static_cast<size_t>(c)];
    std::sort(sizes.rbegin(), sizes.rend());
    throw InvalidInputError(name, "has " + std::to_string(ncomp) +
                                      " connected components (face counts " + join_ints(sizes) +
                                      "); expected one");
  }

  // Boundary loops: next_on_boundary[b] = a for the boundary edge a->b of a face (the hole runs
  // b->a; a manifold vertex has at most one).
  std::vector<int> next_on_boundary(static_cast<size_t>(nv), -1);
  for (size_t f = 0; f < tris.size(); ++f)
    for (int k = 0; k < 3; ++k)
      if (across[3 * f + static_cast<size_t>(k)] < 0)
        next_on_boundary[static_cast<size_t>(tris[f][(k + 1) % 3])] = tris[f][k];
  std::vector<std::vector<int>> loops;
  {
    std::vector<char> done(static_cast<size_t>(nv), 0);
    for (int s = 0; s < nv; ++s) {
      if (next_on_boundary[static_cast<size_t>(s)] < 0 || done[static_cast<size_t>(s)]) continue;
      std::vector<int> loop;
      int v = s;
      while (!done[static_cast<size_t>(v)]) {
        done[static_cast<size_t>(v)] = 1;
        loop.push_back(v);
        v = next_on_boundary[static_cast<size_t>(v)];
        if (v < 0) break;
      }
      loops.push_back(loop);
    }
  }
  Mesh& m = out.mesh;
  std::vector<Eigen::Vector3d> pts(raw.points);
  if (!loops.empty()) {
    std::vector<int> sizes;
    for (auto& l : loops) sizes.push_back(static_cast<int>(l.size()));
    if (!opt.fill_holes) {
      if (opt.require_closed)
        throw InvalidInputError(name, "is open: " + std::to_string(loops.size()) +
                                          " boundary loops (" + join_ints(sizes) +
                                          " edges); hole filling is off");
    } else {
      for (size_t i = 0; i < loops.size(); ++i)
        if (sizes[i] > opt.max_hole_edges)
          throw InvalidInputError(name, "has a hole of " + std::to_string(sizes[i]) +
                                            " boundary edges, larger than the fill limit " +
                                            std::to_string(opt.max_hole_edges) + " (" +
                                            std::to_string(loops.size()) + " loops: " +
                                            join_ints(sizes) + " edges)");
      for (const auto& loop : loops) {
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (int v : loop) c += pts[static_cast<size_t>(v)];
        c /= static_cast<double>(loop.size());
        int cv = static_cast<int>(pts.size());
        pts.push_back(c);
        // The loop runs b->a along each boundary edge a->b of its face, so (c, loop[i],
        // loop[i+1]) closes the hole with matching orientation.
        for (size_t i = 0; i < loop.size(); ++i)
          tris.push_back({cv, loop[i], loop[(i + 1) % loop.size()]});
        flipped.push_back(0);
        rep.filled_holes.push_back(static_cast<int>(loop.size()));
        ++rep.appended_vertices;
        rep.appended_faces += static_cast<int>(loop.size());
      }
    }
  }
  m.V.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f)
    m.F.row(static_cast<Eigen::Index>(f)) << tris[f][0], tris[f][1], tris[f][2];

  // Outward orientation for closed meshes.
  const bool closed = loops.empty() || opt.fill_holes;
  if (closed && signed_volume(m) < 0) {
    if (!opt.repair_orientation && rep.reoriented_faces == 0)
      throw InvalidInputError(name, "faces are wound inward (negative volume)");
    for (int f = 0; f < m.F.rows(); ++f) std::swap(m.F(f, 1), m.F(f, 2));
    for (auto& x : flipped) x ^= 1;
  }
  for (int f = 0; f < nf; ++f) rep.reoriented_faces += flipped[static_cast<size_t>(f)];
  if (rep.reoriented_faces > 0) {
    out.reversed_faces.assign(static_cast<size_t>(m.F.rows()), 0);
    for (int f = 0; f < nf; ++f)
      out.reversed_faces[static_cast<size_t>(f)] = flipped[static_cast<size_t>(f)];
  }
  for (int f = 0; f < m.F.rows(); ++f) {
    Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    if ((b - a).cross(c - a).norm() == 0.0) ++rep.zero_area_faces;
  }
  // Euler characteristic of the closed result: chi = V - E + F = 2 - 2g.
  {
    // The file's edges, plus one spoke per boundary vertex of every filled hole.
    long E = static_cast<long>(edge_count) + rep.appended_faces;
    long chi = m.V.rows() - E + m.F.rows();
    long boundary = (closed ? 0 : static_cast<long>(loops.size()));
    rep.genus = static_cast<int>((2 - chi - boundary) / 2);
  }
  return out;
}

LoadedMesh load_mesh(const std::string& path, const MeshLoadOptions& options) {
  RawMesh raw = read_mesh_raw(path);
  LoadedMesh lm = validate_and_repair(raw, path, options);
  lm.sha256 = sha256_file(path);
  if (lm.report.changed()) log_info(path + ": " + lm.report.summary());
  return lm;
}

}  // namespace xparam
