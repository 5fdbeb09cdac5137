// Replays every input the fuzzers found (tests/fuzz/regressions/<target>/*) and every seed
// (tests/fuzz/seeds/<target>/*) through the same reader entry points as the libFuzzer targets
// (tests/fuzz/fuzz_entry_points.h, built by scripts/fuzz.sh):
//   - a seed must be read or be refused with InvalidInputError;
//   - a regression must be refused with InvalidInputError whose message is one line and names
//     the file (they are all malformed inputs that once crashed, hung or threw something else).
//     A regression file whose name starts with "valid_" is a well-formed input that once
//     misbehaved: it must be accepted.
// Crashes and undefined behaviour show up as a crashing test here, or as a sanitizer report in
// a -DXPARAM_SANITIZE=ON build. Each input runs in a forked child with a time limit, so one
// crashing or hanging input fails only its own test. The inputs are listed when the test is
// built (gtest_discover_tests): re-build after adding files.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <csignal>
#include <cstdio>
#include <cstring>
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
  std::string kind;    ///< "regressions" or "seeds"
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
    for (const auto& f : files) out.push_back({kind, target, f});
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

// Generous: under the sanitizers the slowest seed takes well under a second.
constexpr unsigned kReplaySeconds = 30;

// Exit codes of the child.
enum ChildExit : int {
  kAccepted = 0,
  kRefused = 3,       // InvalidInputError with a one-line message naming the file
  kRefusedBadly = 4,  // InvalidInputError, but the message is not one line naming a file
  kOtherException = 1,
};

TEST_P(FuzzReplay, OnlyInvalidInputErrorEscapes) {
  const FuzzInput& in = GetParam();
  const std::string data = read_all(in.path);
  // What the child would create, made here so it is shared and cleaned up at exit.
  if (in.target == "json_match" || in.target == "json_map") fuzz::fuzz_context();
  if (in.target.rfind("mesh_", 0) == 0) fuzz::detail::temp_dir();
  std::fflush(nullptr);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0) << "fork failed";
  if (pid == 0) {
    alarm(kReplaySeconds);
    int code = kAccepted;
    try {
      const fuzz::FuzzOutcome r = fuzz::run_fuzz_target(
          in.target, reinterpret_cast<const uint8_t*>(data.data()), data.size());
      if (r.refused) {
        const bool one_line = r.message.find('\n') == std::string::npos;
        const bool names_file = !r.file.empty() && r.message.compare(0, r.file.size(), r.file) == 0;
        code = one_line && names_file ? kRefused : kRefusedBadly;
        std::fprintf(stderr, "refused: %s\n", r.message.c_str());
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "unexpected exception %s: %s\n", typeid(e).name(), e.what());
      code = kOtherException;
    } catch (...) {
      std::fprintf(stderr, "unexpected non-std exception\n");
      code = kOtherException;
    }
    std::fflush(nullptr);
    _exit(code);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    FAIL() << in.path << " (" << in.target << "): "
           << (sig == SIGALRM
                   ? "did not finish within " + std::to_string(kReplaySeconds) + " s"
                   : "killed by signal " + std::to_string(sig) + " (" + strsignal(sig) + ")");
  }
  ASSERT_TRUE(WIFEXITED(status));
  const int code = WEXITSTATUS(status);
  ASSERT_NE(code, kOtherException)
      << in.path << " (" << in.target
      << "): an exception other than InvalidInputError escaped (message above)";
  ASSERT_NE(code, kRefusedBadly) << in.path << " (" << in.target
                                 << "): refused, but the message is not one line starting with "
                                    "the file name (message above)";
  ASSERT_TRUE(code == kAccepted || code == kRefused) << in.path << ": child exited with " << code;
  if (in.kind == "regressions") {
    const bool valid = fs::path(in.path).filename().string().rfind("valid_", 0) == 0;
    if (valid)
      EXPECT_EQ(code, kAccepted) << in.path << ": a valid_* regression input must be accepted";
    else
      EXPECT_EQ(code, kRefused) << in.path
                                << ": a regression input must be refused with InvalidInputError";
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
    ASSERT_TRUE(fs::is_directory(root, ec)) << root << " is missing";
    const auto& names = fuzz::fuzz_target_names();
    for (const auto& e : fs::directory_iterator(root))
      EXPECT_TRUE(e.is_directory() && std::find(names.begin(), names.end(),
                                                e.path().filename().string()) != names.end())
          << e.path() << " is not a fuzz target folder";
  }
}

// Every target has seeds (the fuzzers start from them).
TEST(FuzzRegressions, EveryTargetHasSeeds) {
  const std::vector<FuzzInput> seeds = collect("seeds");
  for (const auto& t : fuzz::fuzz_target_names())
    EXPECT_TRUE(
        std::any_of(seeds.begin(), seeds.end(), [&](const FuzzInput& s) { return s.target == t; }))
        << "no seed for " << t << " in tests/fuzz/seeds/" << t;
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
