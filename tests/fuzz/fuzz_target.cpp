// libFuzzer target: one reader of fuzz_entry_points.h (through fuzz_runner.cpp), chosen at
// compile time by XPARAM_FUZZ_TARGET (e.g. "mesh_ply", "json_match"). Anything but success or
// InvalidInputError is reported as a crash (exception type and message on stderr, then abort).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <typeinfo>

#include "common/log.h"

#ifndef XPARAM_FUZZ_TARGET
#error "define XPARAM_FUZZ_TARGET"
#endif

namespace xparam {
namespace fuzz {
void run_fuzz_target_extern(const char* name, const uint8_t* data, size_t size);
void load_fuzz_context();
}  // namespace fuzz
}  // namespace xparam

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  xparam::set_log_level(xparam::LogLevel::kQuiet);
  // Load the context up front so its (valid) files do not count as fuzz findings.
  if (!std::strcmp(XPARAM_FUZZ_TARGET, "json_match") ||
      !std::strcmp(XPARAM_FUZZ_TARGET, "json_map"))
    xparam::fuzz::load_fuzz_context();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    xparam::fuzz::run_fuzz_target_extern(XPARAM_FUZZ_TARGET, data, size);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nxparam-fuzz: %s: unexpected exception %s: %s\n", XPARAM_FUZZ_TARGET,
                 typeid(e).name(), e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "\nxparam-fuzz: %s: unexpected non-std exception\n", XPARAM_FUZZ_TARGET);
    std::abort();
  }
  return 0;
}
