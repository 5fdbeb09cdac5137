// Tests of the software renderer (common/rasterizer.h), the colour maps, vertex colours in
// mesh_io and the xparam-render stage.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "common/color_maps.h"
#include "common/errors.h"
#include "common/log.h"
#include "common/mesh_io.h"
#include "common/rasterizer.h"
#include "stages/render/render.h"
#include "test_support.h"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb_image.h>
#pragma GCC diagnostic pop

using namespace xparam;
using namespace xparam::testing;
namespace fs = std::filesystem;

namespace {

const Eigen::Vector3d kWhite(1, 1, 1);

// A triangle covering the image centre generously, at depth z, in one flat colour.
RenderMesh big_triangle(double z, const Eigen::Vector3d& color) {
  RenderMesh m;
  m.V.resize(3, 3);
  m.V << -1, -1, z, 1, -1, z, 0, 1, z;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  m.color = color;
  m.shading = Shading::kUnlit;
  return m;
}

// Options for one front view of exactly the [-1,1]^2 square (fit box), no antialiasing.
RenderOptions square_options(int w = 64, int h = 64) {
  RenderOptions o;
  o.width = w;
  o.height = h;
  o.views = {named_view("front")};
  o.margin = 0;
  o.supersample = 1;
  o.fit_box = Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1));
  return o;
}

bool near_color(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 2.0 / 255) {
  return (a - b).cwiseAbs().maxCoeff() <= tol;
}

std::string str(const Eigen::Vector3d& c) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f)", c[0], c[1], c[2]);
  return buf;
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

bool binary_exists() { return fs::exists(stage_binary("render")); }

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace

TEST(Rasterizer, CubeFromFrontFillsCentreNotCorners) {
  RenderScene scene;
  RenderMesh m;
  const Mesh cube = unit_cube();
  m.V = cube.V;
  m.F = cube.F;
  scene.meshes.push_back(m);
  RenderOptions o;
  o.width = 120;
  o.height = 90;
  o.views = {named_view("front")};
  const Image img = render_views(scene, o);
  ASSERT_EQ(img.width, 120) << "image width";
  ASSERT_EQ(img.height, 90) << "image height";
  EXPECT_FALSE(near_color(img.rgb(60, 45), kWhite, 0.05))
      << "centre pixel shows background " << str(img.rgb(60, 45));
  for (auto [x, y] : {std::pair{0, 0}, {119, 0}, {0, 89}, {119, 89}})
    EXPECT_TRUE(near_color(img.rgb(x, y), kWhite))
        << "corner (" << x << "," << y << ") is not background: " << str(img.rgb(x, y));
  // The front face (normal toward the camera, lit from near the camera) is not dark.
  EXPECT_GT(img.rgb(60, 45).minCoeff(), 0.4) << "front face too dark: " << str(img.rgb(60, 45));
}

TEST(Rasterizer, ZBufferNearOccludesFarInEitherOrder) {
  const Eigen::Vector3d red(1, 0, 0), blue(0, 0, 1);
  for (bool near_first : {true, false}) {
    RenderScene scene;
    RenderMesh near = big_triangle(0.5, red), far = big_triangle(-0.5, blue);
    if (near_first) {
      scene.meshes = {near, far};
    } else {
      scene.meshes = {far, near};
    }
    const Image img = render_views(scene, square_options());
    EXPECT_TRUE(near_color(img.rgb(32, 32), red))
        << (near_first ? "near drawn first" : "far drawn first")
        << ": centre should be the near red triangle, is " << str(img.rgb(32, 32));
  }
  // The same within one mesh (face order).
  for (bool near_first : {true, false}) {
    RenderMesh m;
    m.V.resize(6, 3);
    m.V << -1, -1, 0.5, 1, -1, 0.5, 0, 1, 0.5, -1, -1, -0.5, 1, -1, -0.5, 0, 1, -0.5;
    m.F.resize(2, 3);
    if (near_first)
      m.F << 0, 1, 2, 3, 4, 5;
    else
      m.F << 3, 4, 5, 0, 1, 2;
    m.face_colors.resize(2, 3);
    m.face_colors << (near_first ? red : blue).transpose(), (near_first ? blue : red).transpose();
    m.shading = Shading::kUnlit;
    RenderScene scene;
    scene.meshes = {m};
    const Image img = render_views(scene, square_options());
    EXPECT_TRUE(near_color(img.rgb(32, 32), red))
        << "one mesh, " << (near_first ? "near face first" : "far face first")
        << ": centre should be red, is " << str(img.rgb(32, 32));
  }
}

TEST(Rasterizer, PerVertexColoursAreInterpolated) {
  RenderMesh m = big_triangle(0, kWhite);
  m.vertex_colors.resize(3, 3);
  m.vertex_colors << 1, 0, 0, 0, 1, 0, 0, 0, 1;  // red bottom-left, green bottom-right, blue top
  RenderScene scene;
  scene.meshes = {m};
  const Image img = render_views(scene, square_options());
  const Eigen::Vector3d bl = img.rgb(8, 60), br = img.rgb(55, 60), top = img.rgb(32, 6);
  EXPECT_GT(bl[0], 0.7) << "near the red vertex: " << str(bl);
  EXPECT_GT(br[1], 0.7) << "near the green vertex: " << str(br);
  EXPECT_GT(top[2], 0.7) << "near the blue vertex: " << str(top);
  const Eigen::Vector3d mid = img.rgb(32, 40);
  EXPECT_GT(mid.minCoeff(), 0.15) << "the middle mixes all three: " << str(mid);
}

TEST(Rasterizer, PerFaceColoursAndSharedEdgesDrawnOnce) {
  // Two triangles forming the square, translucent: a shared edge drawn twice would be darker.
  RenderMesh m;
  m.V.resize(4, 3);
  m.V << -1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  m.face_colors.resize(2, 3);
  m.face_colors << 0, 0, 0, 0, 0, 0;
  m.alpha = 0.5;
  m.shading = Shading::kUnlit;
  RenderScene scene;
  scene.meshes = {m};
  const Image img = render_views(scene, square_options());
  for (int i = 0; i < 64; ++i)
    ASSERT_TRUE(near_color(img.rgb(i, i), Eigen::Vector3d::Constant(0.5)))
        << "diagonal pixel " << i << " (on the shared edge) is " << str(img.rgb(i, i))
        << ", expected exactly one 50% layer";
}

TEST(Rasterizer, TranslucencyBlends) {
  RenderScene scene;
  RenderMesh back = big_triangle(-0.5, Eigen::Vector3d(0, 0, 1));
  RenderMesh front = big_triangle(0.5, Eigen::Vector3d(1, 0, 0));
  front.alpha = 0.5;
  scene.meshes = {front, back};  // translucent listed first: drawn after the opaque one anyway
  const Image img = render_views(scene, square_options());
  EXPECT_TRUE(near_color(img.rgb(32, 32), Eigen::Vector3d(0.5, 0, 0.5)))
      << "50% red over blue should be purple, is " << str(img.rgb(32, 32));
  // Over the white background.
  RenderScene alone;
  alone.meshes = {front};
  const Image img2 = render_views(alone, square_options());
  EXPECT_TRUE(near_color(img2.rgb(32, 32), Eigen::Vector3d(1, 0.5, 0.5)))
      << "50% red over white should be pink, is " << str(img2.rgb(32, 32));
  // A translucent surface behind an opaque one is hidden.
  RenderScene hidden;
  RenderMesh behind = big_triangle(-0.8, Eigen::Vector3d(0, 1, 0));
  behind.alpha = 0.5;
  hidden.meshes = {back, behind};
  const Image img3 = render_views(hidden, square_options());
  EXPECT_TRUE(near_color(img3.rgb(32, 32), Eigen::Vector3d(0, 0, 1)))
      << "translucent green behind opaque blue must not show, got " << str(img3.rgb(32, 32));
}

TEST(Rasterizer, LinesPointsAndLabels) {
  RenderScene scene;
  scene.meshes = {big_triangle(0, Eigen::Vector3d(0, 0, 1))};
  RenderLines behind;  // a horizontal line behind the surface: hidden unless on top
  behind.P.resize(2, 3);
  behind.P << -1, 0, -0.5, 1, 0, -0.5;
  behind.E.resize(1, 2);
  behind.E << 0, 1;
  behind.color = Eigen::Vector3d(1, 0, 0);
  behind.width = 3;
  scene.lines = {behind};
  Image img = render_views(scene, square_options());
  EXPECT_TRUE(near_color(img.rgb(32, 32), Eigen::Vector3d(0, 0, 1)))
      << "a depth-tested line behind the surface shows: " << str(img.rgb(32, 32));
  scene.lines[0].on_top = true;
  img = render_views(scene, square_options());
  EXPECT_TRUE(near_color(img.rgb(32, 32), Eigen::Vector3d(1, 0, 0)))
      << "an on-top line is hidden: " << str(img.rgb(32, 32));

  RenderPoints pts;
  pts.P.resize(1, 3);
  pts.P << 0.5, 0.5, -0.9;  // behind the surface, on top anyway
  pts.color = Eigen::Vector3d(0, 1, 0);
  pts.radius = 4;
  scene.points = {pts};
  img = render_views(scene, square_options());
  EXPECT_TRUE(near_color(img.rgb(48, 16), Eigen::Vector3d(0, 1, 0)))
      << "on-top point not drawn: " << str(img.rgb(48, 16));

  RenderScene labelled;
  RenderLabel l;
  l.position = Eigen::Vector3d(0, 0, 0);
  l.text = "42";
  labelled.labels = {l};
  img = render_views(labelled, square_options());
  int ink = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) ink += img.rgb(x, y).maxCoeff() < 0.2;
  EXPECT_GT(ink, 20) << "label \"42\" drew too few dark pixels";
  EXPECT_EQ(text_width("42", 2), 22) << "two 5-pixel glyphs with a gap, doubled";
}

TEST(Rasterizer, WireframeAndCheckerboard) {
  RenderMesh m;
  m.V.resize(4, 3);
  m.V << -1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  m.color = kWhite;
  m.shading = Shading::kUnlit;
  m.wireframe = true;
  m.wire_color = Eigen::Vector3d(1, 0, 0);
  m.wire_width = 2;
  RenderScene scene;
  scene.meshes = {m};
  Image img = render_views(scene, square_options());
  EXPECT_TRUE(near_color(img.rgb(32, 32), Eigen::Vector3d(1, 0, 0), 0.1))
      << "the diagonal edge should be drawn: " << str(img.rgb(32, 32));
  EXPECT_TRUE(near_color(img.rgb(48, 20), kWhite)) << "off the edges: " << str(img.rgb(48, 20));

  // flat_mesh: the same square from 2D coordinates.
  RenderScene flat;
  flat.meshes = {flat_mesh(m.V.leftCols(2), m.F)};
  flat.meshes[0].wire_color = Eigen::Vector3d(1, 0, 0);
  flat.meshes[0].wire_width = 2;
  img = render_views(flat, square_options());
  EXPECT_TRUE(near_color(img.rgb(32, 32), Eigen::Vector3d(1, 0, 0), 0.1))
      << "flat_mesh: the diagonal edge should be drawn: " << str(img.rgb(32, 32));
  EXPECT_TRUE(near_color(img.rgb(48, 20), Eigen::Vector3d::Constant(0.92)))
      << "flat_mesh: unlit fill " << str(img.rgb(48, 20));

  scene.meshes[0].wireframe = false;
  scene.meshes[0].uv = scene.meshes[0].V.leftCols(2);
  scene.meshes[0].checker_cells = 1;  // cells of size 1: the four quadrants alternate
  scene.meshes[0].checker_contrast = 1;
  img = render_views(scene, square_options());
  EXPECT_TRUE(near_color(img.rgb(48, 16), kWhite)) << "quadrant (+,+): " << str(img.rgb(48, 16));
  EXPECT_TRUE(near_color(img.rgb(16, 16), Eigen::Vector3d::Zero()))
      << "quadrant (-,+): " << str(img.rgb(16, 16));
}

TEST(Rasterizer, ViewsLayoutAndNames) {
  EXPECT_THROW(named_view("diagonal"), std::invalid_argument) << "unknown view accepted";
  EXPECT_THROW(parse_views("front,,top"), std::invalid_argument) << "empty view accepted";
  ASSERT_EQ(parse_views("front, side,top").size(), 3u) << "three views";
  // top: +Z toward the bottom of the image; side: -Z to the right.
  RenderScene scene;
  RenderPoints p;
  p.P.resize(2, 3);
  p.P << 0, 0, 1, 0, 0, -1;
  p.colors.resize(2, 3);
  p.colors << 1, 0, 0, 0, 0, 1;
  p.outline = 0;
  scene.points = {p};
  RenderOptions o;
  o.width = 100;
  o.height = 100;
  o.supersample = 1;
  o.views = {named_view("top")};
  Image img = render_views(scene, o);
  EXPECT_GT(img.rgb(50, 90)[0], 0.9) << "top view: +Z point should be at the bottom";
  EXPECT_GT(img.rgb(50, 10)[2], 0.9) << "top view: -Z point should be at the top";
  o.views = {named_view("side")};
  img = render_views(scene, o);
  EXPECT_GT(img.rgb(90, 50)[2], 0.9) << "side view: -Z point should be on the right";
  // Several views side by side: both halves drawn.
  RenderScene cube;
  RenderMesh m;
  m.V = unit_cube().V;
  m.F = unit_cube().F;
  cube.meshes = {m};
  o.width = 200;
  o.views = parse_views("front,side");
  o.supersample = 2;
  img = render_views(cube, o);
  EXPECT_FALSE(near_color(img.rgb(50, 50), kWhite, 0.05)) << "left view empty";
  EXPECT_FALSE(near_color(img.rgb(150, 50), kWhite, 0.05)) << "right view empty";
  EXPECT_TRUE(near_color(img.rgb(100, 50), kWhite)) << "views overlap in the middle";
}

TEST(Rasterizer, PngWrittenAndReadable) {
  const std::string dir = temp_dir("render");
  RenderScene scene;
  scene.meshes = {big_triangle(0, Eigen::Vector3d(0.2, 0.6, 0.9))};
  const Image img = render_views(scene, square_options(40, 30));
  const std::string path = dir + "/t.png";
  write_png(path, img);
  const std::string bytes = read_all(path);
  ASSERT_GE(bytes.size(), 8u) << "PNG file too short";
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << "PNG signature";
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &n, 4);
  ASSERT_NE(data, nullptr) << "stb_image cannot read the PNG back";
  EXPECT_EQ(w, 40) << "width read back";
  EXPECT_EQ(h, 30) << "height read back";
  bool same = true;
  for (size_t i = 0; i < img.rgba.size() && same; ++i) same = data[i] == img.rgba[i];
  stbi_image_free(data);
  EXPECT_TRUE(same) << "pixels read back differ from the image written";
  std::set<std::string> leftovers;
  for (const auto& e : fs::directory_iterator(dir)) leftovers.insert(e.path().filename().string());
  EXPECT_EQ(leftovers, std::set<std::string>{"t.png"}) << "temporary files left behind";
}

TEST(Rasterizer, OutputIsDeterministic) {
  RenderScene scene;
  const std::string cow = example_mesh("cow.off");
  RenderMesh m;
  if (!cow.empty()) {
    const RawMesh raw = read_mesh_raw(cow);
    m.V.resize(static_cast<int>(raw.points.size()), 3);
    for (size_t i = 0; i < raw.points.size(); ++i)
      m.V.row(static_cast<int>(i)) = raw.points[i].transpose();
    m.F.resize(static_cast<int>(raw.faces.size()), 3);
    for (size_t f = 0; f < raw.faces.size(); ++f)
      for (int k = 0; k < 3; ++k)
        m.F(static_cast<int>(f), k) = raw.faces[f][static_cast<size_t>(k)];
  } else {
    m.V = unit_cube().V;
    m.F = unit_cube().F;
  }
  m.alpha = 0.4;
  m.wireframe = true;
  scene.meshes = {m};
  RenderLabel l;
  l.text = "7";
  scene.labels = {l};
  RenderOptions o;
  o.views = parse_views("front,side,iso");
  o.view_titles = true;
  const std::string a = encode_png(render_views(scene, o));
  const std::string b = encode_png(render_views(scene, o));
  EXPECT_EQ(a, b) << "two renders of the same scene differ";
}

TEST(ColorMaps, CategoricalPaletteStaysDistinct) {
  double dmin = 1e9;
  for (int i = 0; i < 30; ++i)
    for (int j = i + 1; j < 30; ++j)
      dmin = std::min(dmin, (categorical_color(i) - categorical_color(j)).norm());
  EXPECT_GT(dmin, 0.12) << "two of the first 30 categorical colours are nearly equal";
  EXPECT_TRUE(categorical_color(0).isApprox(Eigen::Vector3d(0x1f, 0x77, 0xb4) / 255.0))
      << "id 0 should be Tableau blue";
  EXPECT_TRUE(categorical_color(-1).isApprox(Eigen::Vector3d::Constant(0.6))) << "id -1 grey";
  EXPECT_EQ(categorical_color(5), categorical_color(5)) << "not deterministic";
}

TEST(ColorMaps, ContinuousMapsAndSkeletonColouring) {
  for (ColorMap m : {ColorMap::kViridis, ColorMap::kTurbo, ColorMap::kCoolWarm, ColorMap::kGrey}) {
    for (double t : {-1.0, 0.0, 0.3, 0.7, 1.0, 2.0}) {
      const Eigen::Vector3d c = colormap(t, m);
      EXPECT_TRUE(c.minCoeff() >= 0 && c.maxCoeff() <= 1) << "colour out of [0,1] at t=" << t;
    }
  }
  EXPECT_TRUE(colormap(0, ColorMap::kViridis).isApprox(Eigen::Vector3d(0x44, 0x01, 0x54) / 255.0))
      << "viridis(0)";
  EXPECT_GT(colormap(1, ColorMap::kViridis).sum(), colormap(0, ColorMap::kViridis).sum() + 1)
      << "viridis should go from dark to light";
  EXPECT_GT(colormap(1, ColorMap::kTurbo)[0], colormap(1, ColorMap::kTurbo)[2])
      << "turbo(1) should be red";
  EXPECT_GT(colormap(0, ColorMap::kTurbo)[2], colormap(0, ColorMap::kTurbo)[1])
      << "turbo(0) should be dark blue";
  EXPECT_EQ(parse_color_map("turbo"), ColorMap::kTurbo) << "parse turbo";
  EXPECT_THROW(parse_color_map("jet"), std::invalid_argument) << "unknown map accepted";
  Eigen::VectorXd v(3);
  v << 0, std::nan(""), 10;
  const Eigen::MatrixXd c = scalar_colors(v);
  EXPECT_TRUE(Eigen::Vector3d(c.row(2)).isApprox(colormap(1))) << "maximum maps to 1";
  EXPECT_TRUE(Eigen::Vector3d(c.row(1)).isApprox(Eigen::Vector3d::Constant(0.6))) << "NaN grey";

  const Eigen::Vector3d dark = skeleton_coordinate_color(2, 0.0),
                        mid = skeleton_coordinate_color(2, 0.5),
                        light = skeleton_coordinate_color(2, 1.0);
  EXPECT_LT(dark.sum(), mid.sum()) << "brightness should grow along the branch";
  EXPECT_LT(mid.sum(), light.sum()) << "brightness should grow along the branch";
  EXPECT_TRUE(mid.isApprox(categorical_color(2))) << "the middle is the branch colour";
  const Eigen::MatrixXd sc = skeleton_coordinate_colors({0, 1}, std::vector<double>{0.5, 2.0},
                                                        std::vector<double>{1.0, 4.0});
  EXPECT_TRUE(Eigen::Vector3d(sc.row(0)).isApprox(categorical_color(0))) << "t / length";
  EXPECT_TRUE(Eigen::Vector3d(sc.row(1)).isApprox(categorical_color(1))) << "t / length";
  EXPECT_THROW(skeleton_coordinate_colors({3}, std::vector<double>{0.0}, std::vector<double>{1.0}),
               std::invalid_argument)
      << "branch out of range accepted";
}

TEST(MeshIoColors, PlyAndCoffVertexColoursAreRead) {
  const std::string dir = temp_dir("render");
  Mesh cube = unit_cube();
  MeshWriteOptions o;
  o.vertex_colors.resize(8, 3);
  for (int i = 0; i < 8; ++i) o.vertex_colors.row(i) << (i & 1), (i & 2) / 2, (i & 4) / 4;
  for (std::string name : {"c.ply", "c.off"}) {
    for (bool binary : {false, true}) {
      if (binary && name == "c.off") continue;
      o.binary = binary;
      write_mesh(dir + "/" + name, cube, o);
      const RawMesh raw = read_mesh_raw(dir + "/" + name);
      ASSERT_EQ(raw.colors.size(), 8u) << name << (binary ? " binary" : "") << ": colours read";
      for (int i = 0; i < 8; ++i)
        EXPECT_TRUE(raw.colors[static_cast<size_t>(i)].isApprox(o.vertex_colors.row(i).transpose()))
            << name << ": colour of vertex " << i;
    }
  }
  write_mesh(dir + "/plain.ply", cube);
  EXPECT_TRUE(read_mesh_raw(dir + "/plain.ply").colors.empty()) << "colours invented for PLY";
  write_mesh(dir + "/plain.off", cube);
  EXPECT_TRUE(read_mesh_raw(dir + "/plain.off").colors.empty()) << "colours invented for OFF";
  const std::string coff = write_text(dir, "f.off",
                                      "COFF\n3 1 0\n0 0 0 1.0 0.5 0 1\n1 0 0 0 0.25 1 1\n"
                                      "0 1 0 0.5 0.5 0.5 1\n3 0 1 2\n");
  const RawMesh raw = read_mesh_raw(coff);
  ASSERT_EQ(raw.colors.size(), 3u) << "decimal COFF colours";
  EXPECT_TRUE(raw.colors[0].isApprox(Eigen::Vector3d(1, 0.5, 0))) << "decimals are in [0,1]";
  EXPECT_TRUE(raw.colors[1].isApprox(Eigen::Vector3d(0, 0.25, 1))) << "a decimal file: 0 and 1";
  const std::string fply =
      write_text(dir, "f.ply",
                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                 "property float y\nproperty float z\nproperty float red\n"
                 "property float green\nproperty float blue\nelement face 1\n"
                 "property list uchar int vertex_indices\nend_header\n"
                 "0 0 0 1 0.5 0\n1 0 0 0 0.25 1\n0 1 0 0.5 0.5 0.5\n3 0 1 2\n");
  const RawMesh rawf = read_mesh_raw(fply);
  ASSERT_EQ(rawf.colors.size(), 3u) << "float PLY colours";
  EXPECT_TRUE(near_color(rawf.colors[1], Eigen::Vector3d(0, 0.25, 1), 1.0 / 255))
      << "float PLY colour (8-bit precision through OpenMesh): " << str(rawf.colors[1]);
}

TEST(RenderStage, SkeletonParsingAndScene) {
  const std::string path = "s.json";
  json doc = json::parse(R"({"schema": "xparam.skeleton/1",
    "nodes": [{"id": 0, "position": [0, 0, 0]}, {"id": 1, "position": [1, 0, 0]},
              {"id": 2, "position": [0, 1, 0]}, {"id": 3, "position": [0, 0, 1]}],
    "edges": [[0, 1], [0, 2], [0, 3]]})");
  const SkeletonGraph g = skeleton_graph_from_json(doc, path);
  EXPECT_EQ(g.terminals, (std::vector<int>{1, 2, 3})) << "terminals derived from degrees";
  EXPECT_EQ(g.junctions, (std::vector<int>{0})) << "junctions derived from degrees";
  doc["edges"].push_back({0, 9});
  try {
    skeleton_graph_from_json(doc, path);
    ADD_FAILURE() << "an edge to an unknown node was accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("s.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("edges[3]"), std::string::npos) << e.what();
  }

  RenderInputs in;
  in.mesh = unit_cube();
  in.skeleton = g;
  RenderStageOptions o;
  o.labels = true;
  const RenderScene scene = build_render_scene(o, in);
  ASSERT_EQ(scene.meshes.size(), 1u) << "one surface";
  EXPECT_DOUBLE_EQ(scene.meshes[0].alpha, 0.35) << "translucent under a skeleton by default";
  EXPECT_EQ(scene.labels.size(), 4u) << "every feature node numbered";
  EXPECT_EQ(scene.lines.at(0).E.rows(), 3) << "skeleton edges drawn";
  o.alpha = 0.8;
  EXPECT_DOUBLE_EQ(build_render_scene(o, in).meshes[0].alpha, 0.8) << "--alpha honoured";
}

TEST(RenderStage, ColoursMatchedToTheRepairedMesh) {
  Mesh m = unit_cube();
  std::vector<Eigen::Vector3d> colors(8, Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(match_vertex_colors(colors, m, 8, "c.ply").rows(), 8) << "equal counts";
  // One appended vertex (as hole filling would add) joined to vertices 0 and 1.
  m.V.conservativeResize(9, 3);
  m.V.row(8) << 0, -0.6, -0.6;
  m.F.conservativeResize(13, 3);
  m.F.row(12) << 0, 8, 1;
  const Eigen::MatrixXd c = match_vertex_colors(colors, m, 8, "c.ply");
  EXPECT_TRUE(Eigen::Vector3d(c.row(8)).isApprox(Eigen::Vector3d(1, 0, 0)))
      << "appended vertex gets its neighbours' colour";
  try {
    match_vertex_colors(std::vector<Eigen::Vector3d>(5), m, 8, "c.ply");
    ADD_FAILURE() << "wrong colour count accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_EQ(e.file(), "c.ply") << "error names the colour file";
  }
}

TEST(RenderCli, ExitCodesAndMessages) {
  if (!binary_exists()) GTEST_SKIP() << "xparam-render not built";
  const std::string bin = stage_binary("render");
  const std::string dir = temp_dir("render-cli");
  std::string out;
  int rc = run_command(bin + " --mesh " + dir + "/missing.off --out " + dir + "/a.png", &out);
  EXPECT_EQ(rc, 3) << "missing mesh: " << out;
  EXPECT_EQ(count_lines(out), 1) << "one-line message expected: " << out;
  EXPECT_NE(out.find("missing.off"), std::string::npos) << "message should name the file: " << out;

  Mesh cube = unit_cube();
  write_mesh(dir + "/cube.off", cube);
  Mesh tri;
  tri.V.resize(3, 3);
  tri.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  tri.F.resize(1, 3);
  tri.F << 0, 1, 2;
  MeshWriteOptions wo;
  wo.vertex_colors = Eigen::MatrixXd::Constant(3, 3, 0.5);
  write_mesh(dir + "/tri.ply", tri, wo);
  rc = run_command(bin + " --mesh " + dir + "/cube.off --colors-from " + dir + "/tri.ply --out " +
                       dir + "/b.png",
                   &out);
  EXPECT_EQ(rc, 3) << "--colors-from with a wrong vertex count: " << out;
  EXPECT_EQ(count_lines(out), 1) << "one-line message expected: " << out;
  EXPECT_NE(out.find("tri.ply"), std::string::npos) << "message should name the file: " << out;
  EXPECT_FALSE(fs::exists(dir + "/b.png")) << "no image on error";

  rc = run_command(bin + " --mesh " + dir + "/cube.off --out " + dir + "/c.png --no-such-flag",
                   &out);
  EXPECT_EQ(rc, 2) << "bad flag: " << out;
  rc = run_command(bin + " --mesh " + dir + "/cube.off --out " + dir + "/c.png --views front,up",
                   &out);
  EXPECT_EQ(rc, 2) << "bad view name: " << out;

  // Success, and byte-identical reruns.
  wo.vertex_colors = Eigen::MatrixXd::Constant(8, 3, 0.5);
  write_mesh(dir + "/cube.ply", cube, wo);
  for (const std::string name : {"d1.png", "d2.png"}) {
    rc = run_command(bin + " -q --mesh " + dir + "/cube.ply --out " + dir + "/" + name +
                         " --views front,iso --width 160 --height 120",
                     &out);
    ASSERT_EQ(rc, 0) << "render failed: " << out;
  }
  EXPECT_EQ(read_all(dir + "/d1.png"), read_all(dir + "/d2.png")) << "reruns differ";
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load((dir + "/d1.png").c_str(), &w, &h, &n, 3);
  ASSERT_NE(data, nullptr) << "CLI output unreadable";
  EXPECT_EQ(w, 160) << "--width";
  EXPECT_EQ(h, 120) << "--height";
  stbi_image_free(data);
}

TEST(RenderTiming, ThreeViewsOfDiplodocus) {
  const std::string path = example_mesh("diplodocus.off");
  if (path.empty()) GTEST_SKIP() << "examples not fetched (scripts/fetch-examples.sh)";
  const RawMesh raw = read_mesh_raw(path);
  RenderScene scene;
  RenderMesh m;
  m.V.resize(static_cast<int>(raw.points.size()), 3);
  for (size_t i = 0; i < raw.points.size(); ++i)
    m.V.row(static_cast<int>(i)) = raw.points[i].transpose();
  m.F.resize(static_cast<int>(raw.faces.size()), 3);
  for (size_t f = 0; f < raw.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) m.F(static_cast<int>(f), k) = raw.faces[f][static_cast<size_t>(k)];
  scene.meshes = {m};
  RenderOptions o;
  o.views = parse_views("front,side,iso");
  Stopwatch clock;
  const Image img = render_views(scene, o);
  const double s = clock.seconds();
  RecordProperty("seconds", std::to_string(s));
  EXPECT_LT(s, 2.0) << "800x600, 3 views of " << raw.points.size() << " vertices took " << s
                    << " s";
  EXPECT_EQ(img.width, 800) << "width";
}
