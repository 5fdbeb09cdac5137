#!/usr/bin/env bash
# One command from a fresh clone: installs what is missing, builds, and runs the default
# example pair (cow -> bull) through the whole pipeline into out/cow-bull/.
# Extra arguments go to make, e.g.  scripts/run-example.sh SRC=a.off TGT=b.off OUT=out/ab view
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/fetch-examples.sh"
exec make -f "$root/Makefile.pipeline" -j2 "$@"
