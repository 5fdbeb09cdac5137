// Tests of the report (stages/report: solid checker, checker pieces, disk atlas + OBJ export,
// run_report) and of the attribute transfer (stages/transfer).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <set>
#include <sstream>

#include "common/atomic_write.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/map_io.h"
#include "common/mesh_io.h"
#include "common/synthetic_shapes.h"
#include "stages/report/atlas.h"
#include "stages/report/checker.h"
#include "stages/report/report.h"
#include "stages/transfer/transfer.h"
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
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

// A planar n x n grid of squares in z = 0 over [-1,1]^2 (an open disk-like patch).
Mesh grid_mesh(int n) {
  Mesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      m.V.row(j * (n + 1) + i) << -1.0 + 2.0 * i / n, -1.0 + 2.0 * j / n, 0.0;
  m.F.resize(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

// One part covering the whole grid, its disk = the grid scaled into the unit disk.
PartMapSet grid_partmap(const Mesh& grid) {
  PartMapSet s;
  PartMap p;
  p.id = 0;
  const int n = grid.num_vertices();
  for (int i = 0; i < n; ++i) p.target_vertices.push_back(i);
  p.target_faces = grid.F;
  p.target_uv = grid.V.leftCols(2) / std::sqrt(2.0);
  s.parts.push_back(p);
  s.source_vertices = s.target_vertices = n;
  s.source_faces = s.target_faces = grid.num_faces();
  return s;
}

// Every local file an HTML page references with src="..." or href="..." (not #anchors/URLs).
std::vector<std::string> referenced_files(const std::string& html) {
  std::vector<std::string> out;
  const std::regex re("(?:src|href)=\"([^\"#][^\"]*)\"");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), re); it != std::sregex_iterator();
       ++it) {
    const std::string ref = (*it)[1];
    if (ref.rfind("http:", 0) == 0 || ref.rfind("https:", 0) == 0) continue;
    out.push_back(ref);
  }
  return out;
}

struct Png {
  int w = 0, h = 0;
  std::vector<unsigned char> rgb;
  Vector3d at(int x, int y) const {
    const unsigned char* p = &rgb[3 * (static_cast<size_t>(y) * w + x)];
    return Vector3d(p[0], p[1], p[2]) / 255.0;
  }
};

Png read_png(const std::string& path) {
  Png p;
  int c = 0;
  unsigned char* data = stbi_load(path.c_str(), &p.w, &p.h, &c, 3);
  if (data) {
    p.rgb.assign(data, data + 3 * static_cast<size_t>(p.w) * p.h);
    stbi_image_free(data);
  }
  return p;
}

}  // namespace

// --- the solid checker ---------------------------------------------------------------------

TEST(SolidChecker, IsAProper3DCheckerboard) {
  for (bool coded : {true, false}) {
    SolidChecker ch;
    ch.origin = Vector3d(-0.3, 0.1, 0.7);
    ch.cell = 0.25;
    ch.coded = coded;
    ch.axis = 0;
    ch.axis_lo = -1;
    ch.axis_hi = 1;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> U(-2, 2), inner(0.05, 0.95);
    for (int t = 0; t < 500; ++t) {
      const Vector3d p(U(rng), U(rng), U(rng));
      const Eigen::Vector3i c = ch.cell_index(p);
      // Two points of the same cell: same parity and colour.
      const Vector3d corner = ch.origin + ch.cell * c.cast<double>();
      const Vector3d q = corner + ch.cell * Vector3d(inner(rng), inner(rng), inner(rng));
      ASSERT_EQ(ch.cell_index(q), c) << "sampled point left its cell (coded=" << coded << ")";
      EXPECT_EQ(ch.parity(p), ch.parity(q)) << "same cell, different parity at t=" << t;
      EXPECT_TRUE(ch.color(p).isApprox(ch.color(q))) << "same cell, different colour at t=" << t;
      // The six face neighbours: other parity and a different colour.
      for (int k = 0; k < 3; ++k)
        for (int s : {-1, 1}) {
          const Vector3d r = q + s * ch.cell * Vector3d::Unit(k);
          EXPECT_NE(ch.parity(r), ch.parity(q))
              << "adjacent cells along axis " << k << " share a parity (coded=" << coded << ")";
          EXPECT_GT((ch.color(r) - ch.color(q)).norm(), 0.3)
              << "adjacent cells along axis " << k << " have similar colours (coded=" << coded
              << ")";
        }
      // Parity is the parity of the integer cell coordinates' sum.
      EXPECT_EQ(ch.parity(p), ((c.sum() % 2) + 2) % 2) << "parity formula at t=" << t;
    }
  }
}

TEST(SolidChecker, MadeFromTheTargetBoundingBox) {
  const Mesh cube = unit_cube();
  const SolidChecker ch = make_solid_checker(cube, 8);
  EXPECT_NEAR(ch.cell, std::sqrt(3.0) / 8, 1e-12) << "cell = bbox diagonal / repeat";
  EXPECT_TRUE(ch.origin.isApprox(Vector3d(-0.5, -0.5, -0.5))) << "origin = bbox min";
  EXPECT_THROW(make_solid_checker(cube, 0), AlgorithmError) << "repeat 0 must be refused";
}

TEST(CheckerSoup, PiecesLieInOneCellAndCoverTheMesh) {
  const SyntheticShape cap = make_capsule();
  const Mesh& m = cap.mesh;
  const SolidChecker ch = make_solid_checker(m, 6);
  // A non-trivial image: the mesh twisted about X, so pieces are cut along skewed lines.
  Eigen::MatrixXd image = m.V;
  for (int i = 0; i < m.num_vertices(); ++i) {
    const double a = 0.8 * m.V(i, 0);
    const double y = m.V(i, 1), z = m.V(i, 2);
    image(i, 1) = std::cos(a) * y - std::sin(a) * z;
    image(i, 2) = std::sin(a) * y + std::cos(a) * z;
  }
  const ShadedSoup soup = checker_soup(m, image, ch);
  ASSERT_GT(soup.triangles(), m.num_faces()) << "no face was cut along a cell plane";
  double area = 0;
  for (int t = 0; t < soup.triangles(); ++t) {
    const Vector3d a = soup.V.row(3 * t), b = soup.V.row(3 * t + 1), c = soup.V.row(3 * t + 2);
    area += 0.5 * (b - a).cross(c - a).norm();
    EXPECT_TRUE(soup.albedo.row(3 * t).isApprox(soup.albedo.row(3 * t + 2)))
        << "a piece's corners have different colours (piece " << t << ")";
  }
  EXPECT_NEAR(area, surface_area(m), 1e-9 * surface_area(m))
      << "the pieces do not cover the mesh exactly";
  // Identity image: every piece's centroid is in the cell its colour says.
  const ShadedSoup id = checker_soup(m, m.V, ch);
  for (int t = 0; t < id.triangles(); ++t) {
    const Vector3d c = (id.V.row(3 * t) + id.V.row(3 * t + 1) + id.V.row(3 * t + 2)) / 3.0;
    ASSERT_TRUE(ch.color(c).transpose().isApprox(id.albedo.row(3 * t)))
        << "piece " << t << " coloured with another cell's colour";
  }
}

// --- transfer ------------------------------------------------------------------------------

TEST(Transfer, IdentityMapReproducesConstantAndLinearFields) {
  const SyntheticShape cap = make_capsule();
  const Mesh& m = cap.mesh;
  const SurfaceMap id = identity_surface_map(m.num_vertices(), m.num_vertices(), m);
  Eigen::MatrixXd values(m.num_vertices(), 2);
  for (int i = 0; i < m.num_vertices(); ++i)
    values.row(i) << 3.25, 0.5 * m.V(i, 0) - 2.0 * m.V(i, 1) + m.V(i, 2) + 1.0;
  const Eigen::MatrixXd out = transfer_vertex_values(id, m, values);
  ASSERT_EQ(out.rows(), m.num_vertices()) << "one row per source vertex";
  ASSERT_EQ(out.cols(), 2) << "columns are kept";
  for (int i = 0; i < m.num_vertices(); ++i) {
    EXPECT_NEAR(out(i, 0), 3.25, 1e-12) << "constant field changed at vertex " << i;
    EXPECT_NEAR(out(i, 1), values(i, 1), 1e-12) << "linear field changed at vertex " << i;
  }
}

TEST(Transfer, LinearFieldIsExactAtInteriorImagePoints) {
  // Source vertex i maps to a point inside target face i % F: a linear field must come out as
  // its value at that point.
  const Mesh grid = grid_mesh(6);
  SurfaceMap map;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(0.05, 1.0);
  const int n = 40;
  for (int i = 0; i < n; ++i) {
    const int f = (7 * i) % grid.num_faces();
    Vector3d b(U(rng), U(rng), U(rng));
    b /= b.sum();
    map.target_face.push_back(f);
    map.bary.push_back(b);
    map.position.push_back(surface_point_position(grid, f, b));
  }
  Eigen::MatrixXd values(grid.num_vertices(), 1);
  for (int v = 0; v < grid.num_vertices(); ++v) values(v, 0) = 2.0 * grid.V(v, 0) - grid.V(v, 1);
  const Eigen::MatrixXd out = transfer_vertex_values(map, grid, values);
  for (int i = 0; i < n; ++i)
    EXPECT_NEAR(out(i, 0), 2.0 * map.position[i].x() - map.position[i].y(), 1e-12)
        << "interpolated value wrong at source vertex " << i;
  EXPECT_THROW(transfer_vertex_values(map, grid, Eigen::MatrixXd::Zero(3, 1)), AlgorithmError)
      << "a value table of the wrong length must be refused";
}

TEST(Transfer, TablesAndLandmarksParseAndRoundTrip) {
  const Mesh grid = grid_mesh(4);
  const Eigen::MatrixXd t = parse_value_table("# comment\n1 2\n3.5 nan\n\n-4e-3 5\n", "t.txt");
  ASSERT_EQ(t.rows(), 3) << "blank and comment lines are skipped";
  EXPECT_EQ(t(1, 0), 3.5) << "values parsed";
  EXPECT_TRUE(std::isnan(t(1, 1))) << "nan accepted";
  const Eigen::MatrixXd back = parse_value_table(format_value_table(t), "back.txt");
  EXPECT_EQ(back(2, 0), t(2, 0)) << "format_value_table does not round-trip exactly";
  EXPECT_THROW(parse_value_table("1 2\n3\n", "bad.txt"), InvalidInputError)
      << "ragged rows must be refused";
  EXPECT_THROW(parse_value_table("1 x\n", "bad.txt"), InvalidInputError)
      << "non-numbers must be refused";

  const auto l = parse_landmarks("3\n0.1 0.2 0\n", "l.txt", grid);
  ASSERT_EQ(l.size(), 2u) << "two landmarks";
  EXPECT_EQ(l[0].vertex, 3) << "a single integer is a vertex id";
  EXPECT_TRUE(l[0].point.isApprox(grid.V.row(3).transpose())) << "id -> its position";
  EXPECT_EQ(l[1].vertex, -1) << "three numbers are a point";
  EXPECT_THROW(parse_landmarks("999\n", "l.txt", grid), InvalidInputError)
      << "an id out of range must be refused";

  // Identity map: the nearest image of target vertex v is source vertex v.
  const SurfaceMap id = identity_surface_map(grid.num_vertices(), grid.num_vertices(), grid);
  const auto r = nearest_source_vertices(id, l);
  EXPECT_EQ(r[0].source_vertex, 3) << "identity: landmark vertex 3 -> source vertex 3";
  EXPECT_NEAR(r[0].distance, 0.0, 1e-12) << "identity: zero image distance";
  const auto f = source_landmark_images(id, grid, grid, {l[0]});
  EXPECT_EQ(f[0].nearest_target_vertex, 3) << "source vertex 3 lands on target vertex 3";
}

// --- atlas and OBJ export ------------------------------------------------------------------

TEST(Atlas, ObjExportHasOneVtPerCornerAndValidFaceEntries) {
  const Mesh grid = grid_mesh(8);
  const PartMapSet pm = grid_partmap(grid);
  const SolidChecker ch = make_solid_checker(grid, 5, false);
  const DiskAtlas atlas = build_disk_atlas(pm, grid, ch, 512);
  const SurfaceMap id = identity_surface_map(grid.num_vertices(), grid.num_vertices(), grid);
  const CornerUVs uv = source_corner_uvs(atlas, grid, grid, id, {});
  EXPECT_EQ(uv.unmapped, 0) << "every face of the identity map must find its chart";
  ASSERT_EQ(uv.uv.rows(), 3 * grid.num_faces()) << "one uv per corner";
  for (int r = 0; r < uv.uv.rows(); ++r) {
    ASSERT_TRUE(uv.uv(r, 0) >= 0 && uv.uv(r, 0) <= 1 && uv.uv(r, 1) >= 0 && uv.uv(r, 1) <= 1)
        << "uv out of [0,1] at corner row " << r;
  }
  // The baked texture shows the checker colour of each point: sample away from cell planes.
  int checked = 0;
  for (int f = 0; f < grid.num_faces(); ++f) {
    const Vector3d b(1.0 / 3, 1.0 / 3, 1.0 / 3);
    const Vector3d p = surface_point_position(grid, f, b);
    const Vector3d s = (p - ch.origin) / ch.cell;
    const Vector3d frac = s - s.array().floor().matrix();
    // (z = 0 lies on a cell plane: only x and y decide the cell.)
    if ((frac.head<2>().array() < 0.1).any() || (frac.head<2>().array() > 0.9).any()) continue;
    const Vector2d t = (uv.uv.row(3 * f) + uv.uv.row(3 * f + 1) + uv.uv.row(3 * f + 2)) / 3.0;
    EXPECT_LT((sample_texture(atlas.texture, t) - ch.color(p)).norm(), 0.02)
        << "texture at face " << f << "'s centroid is not the checker colour there";
    ++checked;
  }
  EXPECT_GT(checked, 20) << "too few faces sampled";

  const std::string obj = textured_obj_text(grid, uv, "x.mtl", "mat", "test");
  std::istringstream in(obj);
  std::string line;
  int nv = 0, nvt = 0, nf = 0;
  bool mtllib = false, usemtl = false;
  std::vector<std::pair<int, int>> refs;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") ++nv;
    if (tag == "vt") ++nvt;
    if (tag == "mtllib") mtllib = true;
    if (tag == "usemtl") usemtl = true;
    if (tag == "f") {
      ++nf;
      std::string c;
      int corners = 0;
      while (ls >> c) {
        const size_t slash = c.find('/');
        ASSERT_NE(slash, std::string::npos) << "face entry without /vt: " << line;
        refs.emplace_back(std::stoi(c.substr(0, slash)), std::stoi(c.substr(slash + 1)));
        ++corners;
      }
      EXPECT_EQ(corners, 3) << "triangles only: " << line;
    }
  }
  EXPECT_TRUE(mtllib && usemtl) << "mtllib and usemtl are required for map_Kd";
  EXPECT_EQ(nv, grid.num_vertices()) << "one v per vertex";
  EXPECT_EQ(nvt, 3 * grid.num_faces()) << "one vt per face corner";
  EXPECT_EQ(nf, grid.num_faces()) << "one f per face";
  std::set<int> used_vt;
  for (const auto& [v, t] : refs) {
    EXPECT_TRUE(v >= 1 && v <= nv) << "vertex index out of range: " << v;
    EXPECT_TRUE(t >= 1 && t <= nvt) << "vt index out of range: " << t;
    used_vt.insert(t);
  }
  EXPECT_EQ(static_cast<int>(used_vt.size()), nvt) << "every vt is used by exactly one corner";
  const std::string mtl = textured_mtl_text("mat", "x.png");
  EXPECT_NE(mtl.find("newmtl mat"), std::string::npos) << "material defined";
  EXPECT_NE(mtl.find("map_Kd x.png"), std::string::npos) << "texture referenced";
}

// --- run_report on a synthetic pair ------------------------------------------------------

TEST(Report, IdentityPairWritesAPageWhoseImagesExist) {
  set_log_level(LogLevel::kQuiet);
  const std::string dir = temp_dir("report");
  CapsuleOptions co;
  co.mesh.edge_length = 0.1;
  const SyntheticShape cap = make_capsule(co);
  const std::string mesh_path = dir + "/capsule.off";
  write_mesh(mesh_path, cap.mesh);
  const LoadedMesh lm = load_mesh(mesh_path);
  const int n = lm.mesh.num_vertices();
  const SurfaceMap id = identity_surface_map(n, n, lm.mesh);
  const std::string map_path = dir + "/map.json";
  write_json_document(map_path, surface_map_to_json(id, lm.mesh.num_faces(), json::object()));
  std::string errors;
  for (int i = 0; i < n; ++i) errors += std::to_string(std::abs(lm.mesh.V(i, 0))) + "\n";
  const std::string err_path = write_text(dir, "errors.txt", errors);

  ReportFiles files;
  files.out_dir = dir + "/report";
  files.source_mesh = files.target_mesh = mesh_path;
  files.map = map_path;
  files.ground_truth_errors = err_path;
  ReportOptions o;
  o.panel_width = 200;
  o.panel_height = 160;
  o.supersample = 1;
  const ReportResult r = run_report(o, files);

  ASSERT_TRUE(fs::exists(files.out_dir + "/index.html")) << "index.html not written";
  const std::string html = read_file(files.out_dir + "/index.html");
  const std::vector<std::string> refs = referenced_files(html);
  EXPECT_GE(refs.size(), 3u) << "the page references too few images";
  for (const auto& ref : refs)
    EXPECT_TRUE(fs::exists(fs::path(files.out_dir) / ref)) << "referenced file missing: " << ref;
  for (const char* id : {"checker", "flips", "errors", "metrics", "stages"})
    EXPECT_NE(html.find(std::string("id=\"") + id + "\""), std::string::npos)
        << "section missing: " << id;
  EXPECT_EQ(r.flipped_faces, 0) << "an identity map flips nothing";
  EXPECT_EQ(r.degenerate_faces, 0) << "an identity map has no degenerate images";
  EXPECT_EQ(r.checker_pieces_source, r.checker_pieces_target)
      << "identity: the source is cut exactly like the target";

  // Identity: the source panel of the checker figure equals the target panel, pixel for pixel.
  const Png png = read_png(files.out_dir + "/checker.png");
  ASSERT_GT(png.w, 0) << "checker.png unreadable";
  const int pad = 6, w = o.panel_width;
  double diff = 0;
  int dark = 0;
  for (int y = pad + 22; y < pad + 22 + o.panel_height; ++y)  // below the title bars
    for (int x = 0; x < w; ++x) {
      diff = std::max(diff, (png.at(pad + x, y) - png.at(2 * pad + w + x, y)).norm());
      if (png.at(pad + x, y).maxCoeff() < 0.6) ++dark;
    }
  EXPECT_LT(diff, 1e-9) << "identity map: source and target checker panels differ";
  EXPECT_GT(dark, 200) << "the checker panel shows no dark cells";

  // Deterministic: a second run gives the same bytes.
  const std::string first = read_file(files.out_dir + "/checker.png");
  run_report(o, files);
  EXPECT_EQ(read_file(files.out_dir + "/checker.png"), first) << "report images not deterministic";
  EXPECT_EQ(read_file(files.out_dir + "/index.html"), html) << "index.html not deterministic";

  // Incomplete file groups are usage errors.
  ReportFiles bad = files;
  bad.match = map_path;
  EXPECT_THROW(run_report(o, bad), UsageError) << "--match without skeletons must be refused";
}

TEST(Report, TimingFilesAndErrorsHeaderAppearOnThePage) {
  set_log_level(LogLevel::kQuiet);
  EXPECT_EQ(parse_timing_seconds("# wall-clock seconds of x\n12.5\n"), 12.5)
      << "timing file with a comment line not read";
  EXPECT_EQ(parse_timing_seconds("0.25"), 0.25) << "timing file without newline not read";
  EXPECT_TRUE(std::isnan(parse_timing_seconds("# only a comment\n"))) << "empty timing file";
  EXPECT_TRUE(std::isnan(parse_timing_seconds("soon\n"))) << "garbage timing file";
  EXPECT_TRUE(std::isnan(parse_timing_seconds("-3\n"))) << "negative wall time accepted";
  const std::vector<std::string> c = leading_comments("# first\n#second\n1\n# not leading\n");
  ASSERT_EQ(c.size(), 2u) << "leading comments: only the lines before the first value";
  EXPECT_EQ(c[0], "first") << "leading comments: '# ' not stripped";
  EXPECT_EQ(c[1], "second") << "leading comments: '#' not stripped";

  const std::string dir = temp_dir("report_timings");
  CapsuleOptions co;
  co.mesh.edge_length = 0.15;
  const SyntheticShape cap = make_capsule(co);
  const std::string mesh_path = dir + "/capsule.off";
  write_mesh(mesh_path, cap.mesh);
  const LoadedMesh lm = load_mesh(mesh_path);
  const int n = lm.mesh.num_vertices();
  const std::string map_path = dir + "/map.json";
  write_json_document(map_path, surface_map_to_json(identity_surface_map(n, n, lm.mesh),
                                                    lm.mesh.num_faces(), json::object()));
  std::string errors = "# value: test distance <marker>\n# second header line\n";
  for (int i = 0; i < n; ++i) errors += i % 3 ? std::to_string(0.01 * i) + "\n" : "nan\n";
  ReportFiles files;
  files.out_dir = dir + "/report";
  files.source_mesh = files.target_mesh = mesh_path;
  files.map = map_path;
  files.ground_truth_errors = write_text(dir, "errors.txt", errors);
  files.timings_dir = dir + "/timings";
  ReportOptions o;
  o.panel_width = 120;
  o.panel_height = 100;
  o.supersample = 1;
  o.views = "front";

  // No timings folder at all: no error, a dash in the table.
  run_report(o, files);
  std::string html = read_file(files.out_dir + "/index.html");
  EXPECT_NE(html.find("id=\"timings\""), std::string::npos) << "no timing table on the page";
  EXPECT_NE(html.find("\u2014</td></tr>"), std::string::npos)
      << "a missing timing file is not shown as a dash";
  EXPECT_NE(html.find("value: test distance &lt;marker&gt;"), std::string::npos)
      << "the heat map caption does not quote the errors file's header";
  EXPECT_NE(html.find("second header line"), std::string::npos)
      << "the heat map caption drops a header line";
  EXPECT_NE(html.find(std::to_string(n - (n + 2) / 3) + " of " + std::to_string(n)),
            std::string::npos)
      << "the heat map caption does not count the vertices with a value";

  // The map's stage (reproject) timed: its wall time in the table.
  fs::create_directories(files.timings_dir);
  write_text(files.timings_dir, "reproject.txt",
             "# wall-clock seconds of xparam-reproject\n3.25\n");
  run_report(o, files);
  html = read_file(files.out_dir + "/index.html");
  EXPECT_NE(html.find(">3.25 s</td></tr>"), std::string::npos)
      << "the timing file's wall time is not in the stages table";
  EXPECT_NE(html.find("1 of 1 stages timed"), std::string::npos) << "timed-stage count missing";

  // A malformed timing file: a dash, not an error.
  write_text(files.timings_dir, "reproject.txt", "garbage\n");
  EXPECT_NO_THROW(run_report(o, files)) << "a malformed timing file must not fail the report";
  html = read_file(files.out_dir + "/index.html");
  EXPECT_EQ(html.find(">3.25 s</td></tr>"), std::string::npos) << "stale wall time shown";
  EXPECT_NE(html.find("\u2014</td></tr>"), std::string::npos)
      << "a malformed timing file is not shown as a dash";
}

// --- the executables -----------------------------------------------------------------------

TEST(TransferCli, ExitCodesAndScalarTransfer) {
  const std::string bin = stage_binary("transfer");
  if (!fs::exists(bin)) GTEST_SKIP() << "xparam-transfer not built: " << bin;
  const std::string dir = temp_dir("transfer_cli");
  CapsuleOptions co;
  co.mesh.edge_length = 0.12;
  const SyntheticShape cap = make_capsule(co);
  const std::string mesh_path = dir + "/capsule.off";
  write_mesh(mesh_path, cap.mesh);
  const LoadedMesh lm = load_mesh(mesh_path);
  const int n = lm.mesh.num_vertices();
  const std::string map_path = dir + "/map.json";
  write_json_document(map_path, surface_map_to_json(identity_surface_map(n, n, lm.mesh),
                                                    lm.mesh.num_faces(), json::object()));
  std::string values;
  for (int i = 0; i < n; ++i) values += std::to_string(lm.mesh.V(i, 1)) + "\n";
  const std::string vals = write_text(dir, "values.txt", values);
  const std::string base =
      bin + " -q --map " + map_path + " --source-mesh " + mesh_path + " --target-mesh " + mesh_path;
  std::string log;
  EXPECT_EQ(run_command(base + " --out " + dir + "/o.txt", &log), 2)
      << "no mode must be a usage error: " << log;
  EXPECT_EQ(run_command(base + " --scalars " + dir + "/missing.txt --out " + dir + "/o.txt", &log),
            3)
      << "a missing input must be exit 3: " << log;
  const std::string bad = write_text(dir, "bad.txt", "1\n2\n");
  EXPECT_EQ(run_command(base + " --scalars " + bad + " --out " + dir + "/o.txt", &log), 3)
      << "a table of the wrong length must be exit 3: " << log;
  ASSERT_EQ(run_command(base + " --scalars " + vals + " --out " + dir + "/o.txt", &log), 0) << log;
  const Eigen::MatrixXd out = parse_value_table(read_file(dir + "/o.txt"), "o.txt");
  ASSERT_EQ(out.rows(), n) << "one row per source vertex";
  const Eigen::MatrixXd in = parse_value_table(values, "values");
  EXPECT_LT((out - in).cwiseAbs().maxCoeff(), 1e-12) << "identity transfer changed the values";

  // Colours through a PLY.
  MeshWriteOptions wo;
  wo.vertex_colors = (lm.mesh.V.array() * 0.4 + 0.5).matrix();
  write_mesh(dir + "/coloured.ply", lm.mesh, wo);
  ASSERT_EQ(run_command(base + " --attribute-ply " + dir + "/coloured.ply --out " + dir +
                            "/src_coloured.ply",
                        &log),
            0)
      << log;
  const RawMesh raw = read_mesh_raw(dir + "/src_coloured.ply");
  ASSERT_EQ(static_cast<int>(raw.colors.size()), n) << "colours written for every source vertex";
  EXPECT_LT((raw.colors[5] - wo.vertex_colors.row(5).transpose()).norm(), 0.01)
      << "identity transfer changed a colour";
}
