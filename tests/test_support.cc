#include "test_support.h"

#include <sys/wait.h>

#include <array>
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

}  // namespace xparam::testing
