#include <gtest/gtest.h>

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
