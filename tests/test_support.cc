#include "test_support.h"

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

namespace xparam::testing {
namespace fs = std::filesystem;

namespace {
struct Cleanup {
  std::vector<std::string> dirs;
  ~Cleanup() {
    std::error_code ec;
    for (auto& d : dirs) fs::remove_all(d, ec);
  }
};
Cleanup& cleanup() {
  static Cleanup c;
  return c;
}
}  // namespace

std::string temp_dir(const std::string& tag) {
  std::string tmpl = (fs::temp_directory_path() / ("xparam-" + tag + "-XXXXXX")).string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  char* d = mkdtemp(buf.data());
  if (!d) return "";
  cleanup().dirs.push_back(d);
  return d;
}

std::string write_text(const std::string& dir, const std::string& name, const std::string& content) {
  std::string path = (fs::path(dir) / name).string();
  std::ofstream out(path, std::ios::binary);
  out << content;
  return path;
}

std::string example_mesh(const std::string& name) {
  std::string p = std::string(XPARAM_SOURCE_DIR) + "/examples/data/" + name;
  return fs::exists(p) ? p : "";
}

std::string shared_data(const std::string& rel) {
  const char* env = std::getenv("XPARAM_SHARED_DATA");
  std::string base = env ? std::string(env) : std::string(XPARAM_SOURCE_DIR) + "/../shared/data";
  std::string p = base + "/" + rel;
  return fs::exists(p) ? p : "";
}

std::string stage_binary(const std::string& stage) {
  return std::string(XPARAM_BIN_DIR) + "/xparam-" + stage;
}

int run_command(const std::string& command, std::string* output) {
  std::string cmd = command + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  std::array<char, 4096> buf;
  std::string out;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  int status = pclose(p);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

Mesh unit_cube() {
  Mesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.V.row(i) << ((i & 1) ? 0.5 : -0.5), ((i & 2) ? 0.5 : -0.5), ((i & 4) ? 0.5 : -0.5);
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3,  // z = -0.5
      4, 5, 6, 5, 7, 6,     // z = +0.5
      0, 1, 4, 1, 5, 4,     // y = -0.5
      2, 6, 3, 3, 6, 7,     // y = +0.5
      0, 4, 2, 2, 4, 6,     // x = -0.5
      1, 3, 5, 3, 7, 5;     // x = +0.5
  return m;
}

Mesh icosphere(int level, double radius, double bumps, uint64_t seed) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[static_cast<size_t>(a)] + v[static_cast<size_t>(b)]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> nf;
    for (const auto& tri : f) {
      int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      nf.push_back({tri[0], a, c});
      nf.push_back({tri[1], b, a});
      nf.push_back({tri[2], c, b});
      nf.push_back({a, b, c});
    }
    f.swap(nf);
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Mesh m;
  m.V.resize(static_cast<int>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i)
    m.V.row(static_cast<int>(i)) = radius * (1.0 + bumps * u(rng)) * v[i].transpose();
  m.F.resize(static_cast<int>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<int>(i)) << f[i][0], f[i][1], f[i][2];
  return m;
}


// Boundary loops of a face subset, each in the order of the part's boundary half-edges (part
// on the left), starting at its smallest vertex; loops ordered by that vertex.
std::vector<std::vector<int>> boundary_loops(const Mesh& m, const std::vector<int>& faces) {
  std::map<std::pair<int, int>, int> half;
  for (int f : faces)
    for (int k = 0; k < 3; ++k) half[{m.F(f, k), m.F(f, (k + 1) % 3)}] = 1;
  std::map<int, int> next;
  for (const auto& [e, one] : half)
    if (!half.count({e.second, e.first})) next[e.first] = e.second;
  std::vector<std::vector<int>> loops;
  std::map<int, bool> used;
  for (const auto& [start, unused] : next) {
    if (used[start]) continue;
    std::vector<int> loop;
    int v = start;
    do {
      used[v] = true;
      loop.push_back(v);
      v = next.at(v);
    } while (v != start);
    loops.push_back(loop);
  }
  return loops;
}

// A part side from a face subset: its boundary loops, loop `open` open, the others closed.
PartSide make_side(const Mesh& m, std::vector<int> faces, int open) {
  std::sort(faces.begin(), faces.end());
  PartSide s;
  s.faces = faces;
  s.core_faces = faces;
  int k = 0;
  for (auto& loop : boundary_loops(m, faces)) {
    PartBoundary b;
    b.vertices = loop;
    b.open = (k++ == open);
    s.boundaries.push_back(b);
  }
  return s;
}

}  // namespace xparam::testing
