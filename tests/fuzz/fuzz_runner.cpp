// The entry points of fuzz_entry_points.h compiled once (every fuzz_<target> links this), behind
// a plain function so the per-target translation units stay tiny.
#include "fuzz_entry_points.h"

namespace xparam {
namespace fuzz {

void run_fuzz_target_extern(const char* name, const uint8_t* data, size_t size) {
  run_fuzz_target(name, data, size);
}

void load_fuzz_context() { fuzz_context(); }

}  // namespace fuzz
}  // namespace xparam
