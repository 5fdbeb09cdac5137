// Writes the tiny crafted meshes of the mesh-reader seed corpora and the small synthetic pair the
// JSON seeds and the fuzz context are made from (see tests/fuzz/make-seeds.sh).
//
//   xparam-fuzz-make-seeds <out-dir>
//     <out-dir>/pair/source.off, target.off   quadruped at rest and re-posed (coarse)
//     <out-dir>/mesh_<ext>/<name>.<ext>        tetrahedron, octahedron, quad cube, open box, ...
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/mesh_io.h"
#include "common/synthetic_shapes.h"

using namespace xparam;

namespace {

Mesh tetrahedron() {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return m;
}

Mesh octahedron() {
  Mesh m;
  m.V.resize(6, 3);
  m.V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  m.F.resize(8, 3);
  m.F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  return m;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// Binary STL: 80-byte header, triangle count, per triangle normal + 3 corners + attribute.
void write_binary_stl(const std::string& path, const Mesh& m) {
  std::string out(80, ' ');
  std::memcpy(&out[0], "binary stl written by xparam-fuzz-make-seeds", 44);
  auto put = [&](const void* p, size_t n) { out.append(static_cast<const char*>(p), n); };
  const uint32_t nf = static_cast<uint32_t>(m.F.rows());
  put(&nf, 4);
  for (int f = 0; f < m.F.rows(); ++f) {
    float v[12] = {0, 0, 0};
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) v[3 + 3 * c + k] = static_cast<float>(m.V(m.F(f, c), k));
    put(v, sizeof v);
    const uint16_t attr = 0;
    put(&attr, 2);
  }
  write_text(path, out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <out-dir>\n", argv[0]);
    return 2;
  }
  namespace fs = std::filesystem;
  const std::string dir = argv[1];
  for (const char* sub : {"pair", "mesh_off", "mesh_obj", "mesh_ply", "mesh_stl"})
    fs::create_directories(dir + "/" + sub);

  // The pair: coarse enough that every intermediate stays a few tens of kB.
  QuadrupedOptions rest;
  rest.mesh.edge_length = 0.13;
  const SyntheticShape a = make_quadruped(rest);
  QuadrupedPose pose = rest.pose;
  pose.leg_swing = {{0.35, -0.2, -0.3, 0.25}};
  pose.neck_angle = 0.9;
  pose.tail_angle = 0.0;
  const SyntheticShape b = pose_quadruped(a, rest, pose);
  write_mesh(dir + "/pair/source.off", a.mesh);
  write_mesh(dir + "/pair/target.off", b.mesh);

  // Small closed meshes in every format and encoding the readers support.
  const Mesh tet = tetrahedron(), oct = octahedron();
  for (const char* ext : {"off", "obj", "ply", "stl"}) {
    write_mesh(dir + "/mesh_" + ext + "/tetrahedron." + ext, tet);
    write_mesh(dir + "/mesh_" + ext + "/octahedron." + ext, oct);
  }
  MeshWriteOptions colored;
  colored.vertex_colors = Eigen::MatrixXd::Constant(6, 3, 0.5);
  write_mesh(dir + "/mesh_off/octahedron_coff.off", oct, colored);
  write_mesh(dir + "/mesh_ply/octahedron_color.ply", oct, colored);
  MeshWriteOptions binary;
  binary.binary = true;
  write_mesh(dir + "/mesh_ply/octahedron_binary.ply", oct, binary);
  binary.vertex_colors = colored.vertex_colors;
  write_mesh(dir + "/mesh_ply/octahedron_binary_color.ply", oct, binary);
  write_binary_stl(dir + "/mesh_stl/octahedron_binary.stl", oct);

  // Polygons (triangulated on load), an open box (hole filled on load), inconsistent winding.
  const std::string cube_v = "-1 -1 -1\n1 -1 -1\n1 1 -1\n-1 1 -1\n-1 -1 1\n1 -1 1\n1 1 1\n-1 1 1\n";
  const std::string quads[6] = {"0 3 2 1", "4 5 6 7", "0 1 5 4", "1 2 6 5", "2 3 7 6", "3 0 4 7"};
  std::string off = "OFF\n# a cube of quads\n8 6 0\n" + cube_v, obj = "# a cube of quads\n";
  std::string open = "OFF\n8 5 0\n" + cube_v;
  for (int i = 0; i < 6; ++i) {
    off += "4 " + quads[i] + "\n";
    if (i > 0) open += "4 " + quads[i] + "\n";
  }
  write_text(dir + "/mesh_off/cube_quads.off", off);
  write_text(dir + "/mesh_off/open_box.off", open);
  for (size_t p = 0; p < cube_v.size();) {  // every line of cube_v, the last one included
    size_t e = cube_v.find('\n', p);
    obj += "v " + cube_v.substr(p, e - p) + "\n";
    p = e + 1;
  }
  for (const auto& q : quads) {
    obj += "f";
    size_t p = 0;
    while (p < q.size()) {
      size_t e = q.find(' ', p);
      if (e == std::string::npos) e = q.size();
      obj += " " + std::to_string(std::stoi(q.substr(p, e - p)) + 1) + "/1/1";
      p = e + 1;
    }
    obj += "\n";
  }
  write_text(dir + "/mesh_obj/cube_quads.obj", obj);
  write_text(dir + "/mesh_off/tetrahedron_flipped.off",
             "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 3 1\n3 0 3 2\n3 1 2 3\n");
  write_text(
      dir + "/mesh_obj/tetrahedron_negative.obj",
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf -4 -2 -3\nf -4 -3 -1\nf -4 -1 -2\nf -3 -2 -1\n");
  write_text(dir + "/mesh_ply/tetrahedron_float.ply",
             "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
             "property float z\nproperty float red\nproperty float green\nproperty float blue\n"
             "element face 4\nproperty list uchar int vertex_index\nend_header\n"
             "0 0 0 1 0 0\n1 0 0 0 1 0\n0 1 0 0 0 1\n0 0 1 1 1 1\n"
             "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  return 0;
}
