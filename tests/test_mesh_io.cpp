#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include "common/errors.h"
#include "common/load_mesh.h"
#include "common/mesh_io.h"
#include "test_support.h"

using namespace xparam;
using xparam::testing::temp_dir;
using xparam::testing::unit_cube;
using xparam::testing::write_text;

namespace {

// Expects load_mesh(path) to throw InvalidInputError whose message names the file and contains
// `needle`.
void expect_invalid(const std::string& path, const std::string& needle,
                    const MeshLoadOptions& opt = MeshLoadOptions()) {
  try {
    load_mesh(path, opt);
    FAIL() << "load_mesh accepted " << path << " (expected an error containing '" << needle << "')";
  } catch (const InvalidInputError& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << "message does not name the file: " << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << "message lacks '" << needle << "': " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
  }
}

const char* kCubeOff =
    "OFF\n8 12 0\n-0.5 -0.5 -0.5\n0.5 -0.5 -0.5\n-0.5 0.5 -0.5\n0.5 0.5 -0.5\n"
    "-0.5 -0.5 0.5\n0.5 -0.5 0.5\n-0.5 0.5 0.5\n0.5 0.5 0.5\n"
    "3 0 2 1\n3 1 2 3\n3 4 5 6\n3 5 7 6\n3 0 1 4\n3 1 5 4\n3 2 6 3\n3 3 6 7\n"
    "3 0 4 2\n3 2 4 6\n3 1 3 5\n3 3 7 5\n";

}  // namespace

TEST(MeshIo, RoundTripEveryFormat) {
  std::string dir = temp_dir("meshio");
  Mesh cube = unit_cube();
  for (std::string ext : {"off", "obj", "ply", "stl"}) {
    for (bool binary : {false, true}) {
      if (binary && ext != "ply") continue;
      std::string path = dir + "/cube" + (binary ? "_bin." : ".") + ext;
      MeshWriteOptions o;
      o.binary = binary;
      write_mesh(path, cube, o);
      LoadedMesh lm = load_mesh(path);
      ASSERT_EQ(lm.mesh.num_vertices(), 8) << ext << (binary ? " binary" : "") << ": vertex count";
      ASSERT_EQ(lm.mesh.num_faces(), 12) << ext << ": face count";
      EXPECT_FALSE(lm.report.changed()) << ext << ": a clean cube was repaired: " << lm.report.summary();
      EXPECT_NEAR(signed_volume(lm.mesh), 1.0, 1e-9) << ext << ": volume of the unit cube";
      if (ext != "stl") {  // STL has no shared vertices: order follows first use
        EXPECT_TRUE(lm.mesh.V.isApprox(cube.V)) << ext << ": vertex positions changed";
        EXPECT_EQ(lm.mesh.F, cube.F) << ext << ": faces changed";
      }
    }
  }
}

TEST(MeshIo, ColouredPlyAndGraphWrite) {
  std::string dir = temp_dir("meshio");
  Mesh cube = unit_cube();
  MeshWriteOptions o;
  o.vertex_colors = Eigen::MatrixXd::Constant(8, 3, 0.5);
  write_mesh(dir + "/c.ply", cube, o);
  EXPECT_EQ(load_mesh(dir + "/c.ply").mesh.num_faces(), 12) << "coloured PLY does not read back";
  Eigen::MatrixXi e(1, 2);
  e << 0, 1;
  write_ply_graph(dir + "/g.ply", cube.V, e);
  std::ifstream in(dir + "/g.ply");
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("element edge 1"), std::string::npos) << "graph PLY lacks the edge element";
}

TEST(MeshValidation, EachDefectIsReported) {
  std::string d = temp_dir("meshval");
  expect_invalid(write_text(d, "empty.off", ""), "empty");
  expect_invalid(d + "/missing.off", "does not exist");
  expect_invalid(write_text(d, "x.xyz", "1 2 3\n"), "unsupported");
  expect_invalid(write_text(d, "trunc.off", std::string(kCubeOff).substr(0, 120)), "truncated");
  expect_invalid(write_text(d, "garbage.ply", std::string("\x01\x02\x03garbage\xff", 11)), "parse");
  std::string nan = kCubeOff;
  nan.replace(nan.find("-0.5 -0.5 -0.5"), 4, "nan ");
  expect_invalid(write_text(d, "nan.off", nan), "non-finite");
  expect_invalid(write_text(d, "range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"), "out of range");
  expect_invalid(write_text(d, "degen.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1\n"), "degenerate");
  std::string dup = kCubeOff;
  dup.replace(dup.find("8 12 0"), 6, "8 13 0");
  dup += "3 3 7 5\n";
  expect_invalid(write_text(d, "dup.off", dup), "duplicates");
  std::string unref = kCubeOff;
  unref.replace(unref.find("8 12 0"), 6, "9 12 0");
  unref.insert(unref.find("3 0 2 1"), "5 5 5\n");
  expect_invalid(write_text(d, "unref.off", unref), "unreferenced");
  // Two cubes: two components.
  std::string two = "OFF\n16 24 0\n";
  std::string body = std::string(kCubeOff).substr(std::string(kCubeOff).find("-0.5"));
  std::string verts = body.substr(0, body.find("3 0 2 1"));
  std::string faces = body.substr(body.find("3 0 2 1"));
  std::string faces2;
  {
    std::istringstream fs(faces);
    int n, a, b, c;
    while (fs >> n >> a >> b >> c)
      faces2 += "3 " + std::to_string(a + 8) + " " + std::to_string(b + 8) + " " + std::to_string(c + 8) + "\n";
  }
  std::string verts2;
  {
    std::istringstream vs(verts);
    double x, y, z;
    while (vs >> x >> y >> z)
      verts2 += std::to_string(x + 3) + " " + std::to_string(y) + " " + std::to_string(z) + "\n";
  }
  expect_invalid(write_text(d, "two.off", two + verts + verts2 + faces + faces2), "2 connected components");
  // Non-manifold edge: three triangles on one edge.
  expect_invalid(write_text(d, "nme.off",
                            "OFF\n5 3 0\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n0 0 1\n3 0 1 2\n3 1 0 3\n3 0 1 4\n"),
                 "non-manifold edge");
  // Non-manifold vertex: two tetrahedra sharing one vertex.
  expect_invalid(write_text(d, "nmv.off",
                            "OFF\n7 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n-1 0 0\n0 -1 0\n0 0 -1\n"
                            "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 0 5 4\n3 0 4 6\n3 0 6 5\n3 4 5 6\n"),
                 "non-manifold vertex");
}

TEST(MeshValidation, RepairsOrientationAndReportsIt) {
  std::string d = temp_dir("meshfix");
  std::string flipped = kCubeOff;
  flipped.replace(flipped.find("3 1 5 4"), 7, "3 1 4 5");
  LoadedMesh lm = load_mesh(write_text(d, "flip.off", flipped));
  EXPECT_EQ(lm.report.reoriented_faces, 1) << "one wrongly wound face should be re-oriented";
  EXPECT_NEAR(signed_volume(lm.mesh), 1.0, 1e-9) << "repaired cube must face outward";
  // An inward cube: every face flipped.
  std::string inward = kCubeOff;
  for (const char* a : {"3 0 2 1", "3 1 2 3", "3 4 5 6", "3 5 7 6", "3 0 1 4", "3 1 5 4", "3 2 6 3",
                        "3 3 6 7", "3 0 4 2", "3 2 4 6", "3 1 3 5", "3 3 7 5"}) {
    std::string s(a), r = s;
    std::swap(r[4], r[6]);
    inward.replace(inward.find(s), s.size(), r);
  }
  lm = load_mesh(write_text(d, "in.off", inward));
  EXPECT_EQ(lm.report.reoriented_faces, 12) << "inward cube: all 12 faces re-oriented";
  EXPECT_GT(signed_volume(lm.mesh), 0) << "inward cube not turned outward";
  MeshLoadOptions strict;
  strict.repair_orientation = false;
  expect_invalid(write_text(d, "flip2.off", flipped), "inconsistently", strict);
}

TEST(MeshValidation, FillsSmallHolesKeepingIndices) {
  std::string d = temp_dir("meshhole");
  // Cube without its two top triangles: one hole of 4 edges.
  std::string open = kCubeOff;
  open.replace(open.find("8 12 0"), 6, "8 10 0");
  open.erase(open.find("3 4 5 6\n"), 8);
  open.erase(open.find("3 5 7 6\n"), 8);
  std::string path = write_text(d, "open.off", open);
  LoadedMesh lm = load_mesh(path);
  ASSERT_EQ(lm.report.filled_holes.size(), 1u) << "one hole expected";
  EXPECT_EQ(lm.report.filled_holes[0], 4) << "hole size";
  EXPECT_EQ(lm.mesh.num_vertices(), 9) << "one appended centroid vertex";
  EXPECT_EQ(lm.mesh.num_faces(), 14) << "four fan faces appended";
  EXPECT_TRUE(lm.mesh.V.topRows(8).isApprox(unit_cube().V)) << "original vertices moved";
  EXPECT_NEAR(signed_volume(lm.mesh), 1.0, 1e-9) << "filled cube volume";
  EXPECT_EQ(lm.report.genus, 0) << "filled cube genus";
  MeshLoadOptions nofill;
  nofill.fill_holes = false;
  expect_invalid(path, "boundary loops", nofill);
  MeshLoadOptions tiny;
  tiny.max_hole_edges = 3;
  expect_invalid(path, "larger than the fill limit", tiny);
}

TEST(MeshValidation, TriangulatesPolygons) {
  std::string d = temp_dir("meshquad");
  std::string quads =
      "OFF\n8 6 0\n-0.5 -0.5 -0.5\n0.5 -0.5 -0.5\n-0.5 0.5 -0.5\n0.5 0.5 -0.5\n"
      "-0.5 -0.5 0.5\n0.5 -0.5 0.5\n-0.5 0.5 0.5\n0.5 0.5 0.5\n"
      "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";
  std::string path = write_text(d, "quad.off", quads);
  LoadedMesh lm = load_mesh(path);
  EXPECT_EQ(lm.mesh.num_faces(), 12) << "6 quads -> 12 triangles";
  EXPECT_EQ(lm.report.triangulated_polygons, 6) << "triangulation count";
  MeshLoadOptions o;
  o.triangulate = false;
  expect_invalid(path, "only triangles", o);
}

TEST(MeshValidation, RealExamplesLoadClean) {
  for (std::string name : {"cow.off", "bull.off"}) {
    std::string p = xparam::testing::example_mesh(name);
    if (p.empty()) GTEST_SKIP() << "examples not fetched (scripts/fetch-examples.sh)";
    LoadedMesh lm = load_mesh(p);
    EXPECT_EQ(lm.report.genus, 0) << name << " genus";
    EXPECT_EQ(lm.report.filled_holes.size(), 0u) << name << " should be closed";
  }
}

TEST(MeshValidation, SharedDataDefectsAreRepaired) {
  std::string horse5 = xparam::testing::shared_data("tosca/horse5.off");
  if (horse5.empty()) GTEST_SKIP() << "../shared/data not present";
  LoadedMesh lm = load_mesh(horse5);
  EXPECT_EQ(lm.report.reoriented_faces, 108) << "horse5 has 108 reversed faces (MANIFEST)";
  std::string cat = xparam::testing::shared_data("tosca/cat0.off");
  lm = load_mesh(cat);
  ASSERT_EQ(lm.report.filled_holes.size(), 2u) << "cat0 has two eye holes";
  EXPECT_EQ(lm.mesh.num_vertices(), 27894 + 2) << "cat0: two appended vertices";
  EXPECT_EQ(lm.report.genus, 0) << "cat0 genus after filling";
  std::string camel = xparam::testing::shared_data("sumner/camel_ref.obj");
  EXPECT_THROW(load_mesh(camel), InvalidInputError) << "sumner camel is non-manifold";
}

namespace {

// The unit cube as a binary PLY in either byte order, with extra properties (normals, alpha, a
// face colour), an extra element and double coordinates, written by hand.
std::string cube_ply_binary(bool big_endian) {
  const Mesh cube = unit_cube();
  std::string s = std::string("ply\r\nformat ") +
                  (big_endian ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\r\ncomment by hand\r\nobj_info none\r\n"
                  "element vertex 8\r\nproperty double x\r\nproperty double y\r\n"
                  "property double z\r\nproperty float nx\r\nproperty uchar red\r\n"
                  "property uchar green\r\nproperty uchar blue\r\nproperty uchar alpha\r\n"
                  "element face 12\r\nproperty list uint8 int32 vertex_indices\r\n"
                  "property uchar red\r\n"
                  "element material 1\r\nproperty list ushort float values\r\n"
                  "end_header\r\n";
  auto put = [&](const void* p, size_t n) {
    std::string b(static_cast<const char*>(p), n);
    if (big_endian) std::reverse(b.begin(), b.end());
    s += b;
  };
  for (int i = 0; i < 8; ++i) {
    for (int k = 0; k < 3; ++k) {
      const double d = cube.V(i, k);
      put(&d, 8);
    }
    const float nx = 0.5f;
    put(&nx, 4);
    const unsigned char rgba[4] = {255, 0, static_cast<unsigned char>(i * 10), 255};
    s.append(reinterpret_cast<const char*>(rgba), 4);
  }
  for (int f = 0; f < 12; ++f) {
    s += '\3';
    for (int k = 0; k < 3; ++k) {
      const int32_t v = cube.F(f, k);
      put(&v, 4);
    }
    s += '\7';
  }
  const uint16_t n = 2;
  put(&n, 2);
  for (float x : {1.0f, 2.0f}) put(&x, 4);
  return s;
}

}  // namespace

TEST(MeshIo, PlyByteOrdersExtraPropertiesAndElements) {
  const std::string d = temp_dir("meshply");
  const Mesh cube = unit_cube();
  for (bool big : {false, true}) {
    const std::string path = write_text(d, big ? "be.ply" : "le.ply", cube_ply_binary(big));
    const RawMesh raw = read_mesh_raw(path);
    ASSERT_EQ(raw.points.size(), 8u) << path;
    ASSERT_EQ(raw.faces.size(), 12u) << path;
    for (int i = 0; i < 8; ++i)
      EXPECT_TRUE(raw.points[static_cast<size_t>(i)].isApprox(cube.V.row(i).transpose()))
          << path << ": vertex " << i;
    for (int f = 0; f < 12; ++f)
      EXPECT_EQ(raw.faces[static_cast<size_t>(f)],
                (std::vector<int>{cube.F(f, 0), cube.F(f, 1), cube.F(f, 2)}))
          << path << ": face " << f;
    ASSERT_EQ(raw.colors.size(), 8u) << path << ": uchar colours";
    EXPECT_TRUE(raw.colors[3].isApprox(Eigen::Vector3d(1, 0, 30 / 255.0))) << path;
    EXPECT_NEAR(signed_volume(load_mesh(path).mesh), 1.0, 1e-9) << path;
  }
  // ASCII with CRLF line ends, tabs, a vertex_index list and a trailing newline missing.
  const std::string ascii = write_text(
      d, "crlf.ply",
      "ply\r\nformat ascii 1.0\r\nelement vertex 4\r\nproperty float x\r\nproperty float y\r\n"
      "property float z\r\nelement face 4\r\nproperty list uchar int vertex_index\r\n"
      "end_header\r\n0 0 0\r\n1\t0 0\r\n0 1 0\r\n0 0 1\r\n3 0 2 1\r\n3 0 1 3\r\n3 0 3 2\r\n3 1 2 "
      "3");
  EXPECT_EQ(load_mesh(ascii).mesh.num_faces(), 4) << "CRLF ASCII PLY";
}

TEST(MeshValidation, MalformedPlyIsRefusedCleanly) {
  const std::string d = temp_dir("meshplybad");
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  expect_invalid(write_text(d, "magic.ply", "PLY\n" + head.substr(4) + body), "not a PLY file");
  expect_invalid(write_text(d, "noend.ply", head.substr(0, head.size() - 11)), "end_header");
  std::string big = head;
  big.replace(big.find("vertex 3"), 8, "vertex 4294967295");
  expect_invalid(write_text(d, "count.ply", big + body), "announces 4294967295 vertices");
  std::string nan_count = head;
  nan_count.replace(nan_count.find("face 1"), 6, "face x");
  expect_invalid(write_text(d, "nancount.ply", nan_count + body), "not a non-negative integer");
  std::string type = head;
  type.replace(type.find("float y"), 7, "float7 y");
  expect_invalid(write_text(d, "type.ply", type + body), "unknown property type");
  std::string order = head;
  order.replace(order.find("element vertex 3\n"), 17, "");
  expect_invalid(write_text(d, "order.ply", order + body), "property before any element");
  expect_invalid(write_text(d, "trunc.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1"), "truncated");
  expect_invalid(write_text(d, "list.ply", head + "0 0 0\n1 0 0\n0 1 0\n1e300 0 1 2\n"),
                 "bad list length");
  expect_invalid(write_text(d, "index.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 4294967296\n"),
                 "bad vertex index");
  expect_invalid(write_text(d, "number.ply", head + "0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n"),
                 "bad number");
  std::string bin = cube_ply_binary(false);
  expect_invalid(write_text(d, "bintrunc.ply", bin.substr(0, bin.size() - 20)), "truncated");
  std::string noxyz = head;
  noxyz.replace(noxyz.find("float z"), 7, "float w");
  expect_invalid(write_text(d, "noz.ply", noxyz + body), "no scalar property z");
}

TEST(MeshValidation, HeaderCountsAreCheckedAgainstTheFileSize) {
  const std::string d = temp_dir("meshcount");
  expect_invalid(write_text(d, "v.off", "OFF\n4294967295 1 0\n0 0 0\n"),
                 "announces 4294967295 vertices but the file is only 25 bytes");
  expect_invalid(write_text(d, "f.off", "OFF\n3 4294967295 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                 "announces 4294967295 faces");
  expect_invalid(write_text(d, "i.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 4294967296\n"),
                 "bad vertex index");
  expect_invalid(write_text(d, "i.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4294967297\n"),
                 "bad face index");
}

TEST(MeshValidation, TruncatedBinaryStlIsNamed) {
  const std::string d = temp_dir("meshstl");
  std::string stl(80, ' ');
  stl += std::string("\x02\x00\x00\x00", 4) + std::string(50, '\0');  // announces 2, holds 1
  expect_invalid(write_text(d, "short.stl", stl), "announces 2 triangles");
  expect_invalid(write_text(d, "tiny.stl", "abc"), "not an STL file");
}
