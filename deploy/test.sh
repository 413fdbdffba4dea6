#!/usr/bin/env bash
# The README's second command: install what is missing, build into build/, run every test.
# Exits non-zero on any failure. Extra arguments go to ctest (e.g. -L planner, -LE slow).
# Without arguments it first fuzzes the PCD loader, the scenario loader and the wire for
# ${FUZZ_SECONDS:-60} s each (deploy/fuzz.sh, clang build in build-fuzz/; FUZZ_SECONDS=0
# skips), so that ctest's summary is the last thing it prints; then ctest runs.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh"
fuzz_seconds=${FUZZ_SECONDS:-60}
if [ $# -eq 0 ] && [ "$fuzz_seconds" != 0 ]; then
  "$root/deploy/fuzz.sh" "$fuzz_seconds"
fi
cd "${BUILD_DIR:-$root/build}"
ctest --output-on-failure -j "${JOBS:-$(nproc)}" "$@"
