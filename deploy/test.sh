#!/usr/bin/env bash
# The README's second command: install what is missing, build into build/, run every test.
# Exits non-zero on any failure. Extra arguments go to ctest (e.g. -L planner, -LE slow).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh"
cd "${BUILD_DIR:-$root/build}"
ctest --output-on-failure -j "${JOBS:-$(nproc)}" "$@"
