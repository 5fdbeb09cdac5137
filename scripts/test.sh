#!/usr/bin/env bash
# One command from a fresh clone: installs what is missing, builds, and runs the whole test
# suite (unit tests + integration tests of the executables and the Makefile).
# Environment: BUILD_DIR (default build), XPARAM_SANITIZE=1 for an ASan/UBSan build.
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
