// libFuzzer target: one reader of fuzz_entry_points.h, chosen at compile time by
// XPARAM_FUZZ_TARGET (e.g. "mesh_ply", "json_match"). Anything but success or InvalidInputError
// is reported as a crash (uncaught exception type and message on stderr, then abort).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <typeinfo>

#include "common/log.h"
#include "fuzz_entry_points.h"

#ifndef XPARAM_FUZZ_TARGET
#error "define XPARAM_FUZZ_TARGET"
#endif

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  xparam::set_log_level(xparam::LogLevel::kQuiet);
  // Load the context up front so its (valid) files do not count as fuzz findings.
  const std::string name = XPARAM_FUZZ_TARGET;
  if (name == "json_match" || name == "json_map") xparam::fuzz::fuzz_context();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    xparam::fuzz::run_fuzz_target(XPARAM_FUZZ_TARGET, data, size);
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
