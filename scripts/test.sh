#!/usr/bin/env bash
# One command from a fresh clone: installs what is missing, builds, and runs the whole test
# suite (unit tests + integration tests of the executables and the Makefile), then the default
# example (cow -> bull) under AddressSanitizer + UndefinedBehaviorSanitizer (scripts/sanitize.sh,
# its own build folder BUILD_DIR-asan; on 2 cores about 6-7 minutes, nearly all of it compiling).
# Environment: BUILD_DIR (default build), XPARAM_SANITIZE=1 for an ASan/UBSan build of the whole
# suite (the separate sanitizer step is then skipped), XPARAM_TEST_SANITIZE=0 to skip that step.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
bash "$root/scripts/install-deps.sh" --test
bash "$root/scripts/fetch-examples.sh"
san=OFF
[ "${XPARAM_SANITIZE:-0}" = 1 ] && san=ON
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DXPARAM_SANITIZE=$san >/dev/null
cmake --build "$build" -j2
ctest --test-dir "$build" --output-on-failure -j2 --timeout 900
if [ "$san" = OFF ] && [ "${XPARAM_TEST_SANITIZE:-1}" != 0 ]; then
  XPARAM_ASAN_BUILD="${XPARAM_ASAN_BUILD:-${build%/}-asan}" bash "$root/scripts/sanitize.sh"
fi
