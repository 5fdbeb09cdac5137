// Replays every input the fuzzers found (tests/fuzz/regressions/<target>/*) and every seed
// (tests/fuzz/seeds/<target>/*) through the same reader entry points as the libFuzzer targets
// (tests/fuzz/fuzz_entry_points.h): each must either be read or be refused with
// InvalidInputError. Crashes and undefined behaviour show up as a crashing test here, or as a
// sanitizer report in a -DXPARAM_SANITIZE=ON build.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <typeinfo>
#include <vector>

#define XPARAM_FUZZ_CONTEXT_DIR XPARAM_SOURCE_DIR "/tests/fuzz/context"
#include "common/log.h"
#include "fuzz/fuzz_entry_points.h"

namespace fs = std::filesystem;
using namespace xparam;

namespace {

struct FuzzInput {
  std::string target;  ///< fuzz target name (= folder name)
  std::string path;    ///< the input file
};

// Every file under tests/fuzz/<kind>/<target>/, in sorted order (deterministic test names).
std::vector<FuzzInput> collect(const std::string& kind) {
  std::vector<FuzzInput> out;
  const fs::path root = fs::path(XPARAM_SOURCE_DIR) / "tests" / "fuzz" / kind;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return out;
  for (const auto& target : fuzz::fuzz_target_names()) {
    const fs::path dir = root / target;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file()) files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) out.push_back({target, f});
  }
  return out;
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The test name: target_file (alphanumerics only).
std::string input_name(const testing::TestParamInfo<FuzzInput>& info) {
  std::string n = info.param.target + "_" + fs::path(info.param.path).filename().string();
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
}

class FuzzReplay : public testing::TestWithParam<FuzzInput> {
 protected:
  static void SetUpTestSuite() { set_log_level(LogLevel::kQuiet); }
};

TEST_P(FuzzReplay, OnlyInvalidInputErrorEscapes) {
  const FuzzInput& in = GetParam();
  const std::string data = read_all(in.path);
  try {
    fuzz::run_fuzz_target(in.target, reinterpret_cast<const uint8_t*>(data.data()), data.size());
  } catch (const std::exception& e) {
    ADD_FAILURE() << in.path << " (" << in.target << "): unexpected exception "
                  << typeid(e).name() << ": " << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(Regressions, FuzzReplay, testing::ValuesIn(collect("regressions")),
                         input_name);
INSTANTIATE_TEST_SUITE_P(Seeds, FuzzReplay, testing::ValuesIn(collect("seeds")), input_name);
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(FuzzReplay);

// The folders are named after targets that exist (a typo would silently skip its files).
TEST(FuzzRegressions, FoldersNameKnownTargets) {
  for (const char* kind : {"regressions", "seeds"}) {
    const fs::path root = fs::path(XPARAM_SOURCE_DIR) / "tests" / "fuzz" / kind;
    std::error_code ec;
    if (!fs::is_directory(root, ec)) continue;
    const auto& names = fuzz::fuzz_target_names();
    for (const auto& e : fs::directory_iterator(root))
      if (e.is_directory())
        EXPECT_NE(std::find(names.begin(), names.end(), e.path().filename().string()), names.end())
            << e.path() << " is not a fuzz target folder";
  }
}

// The context the match and map readers are checked against loads.
TEST(FuzzRegressions, ContextLoads) {
  const fuzz::FuzzContext& c = fuzz::fuzz_context();
  EXPECT_GT(c.source_vertices, 0);
  EXPECT_GT(c.target_mesh.num_faces(), 0);
  EXPECT_FALSE(c.source_skeleton.nodes.empty());
  EXPECT_FALSE(c.target_skeleton.nodes.empty());
}

}  // namespace
