#!/usr/bin/env bash
# The README's second command: install what is missing, build into build/, run every test.
# Exits non-zero on any failure. Extra arguments go to ctest (e.g. -L planner, -LE slow).
# Without arguments it first lints (deploy/lint.sh: the rooms' include rule and clang-tidy;
# LINT=0 skips) and fuzzes the PCD loader, the scenario loader and the wire for
# ${FUZZ_SECONDS:-60} s each (deploy/fuzz.sh, clang build in build-fuzz/; FUZZ_SECONDS=0
# skips), so that ctest's summary is the last thing it prints; then ctest runs.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh"
if [ $# -eq 0 ] && [ "${LINT:-1}" != 0 ]; then
  "$root/deploy/lint.sh" "${BUILD_DIR:-$root/build}"
fi
fuzz_seconds=${FUZZ_SECONDS:-60}
if [ $# -eq 0 ] && [ "$fuzz_seconds" != 0 ]; then
  "$root/deploy/fuzz.sh" "$fuzz_seconds"
fi
cd "${BUILD_DIR:-$root/build}"
ctest --output-on-failure -j "${JOBS:-$(nproc)}" "$@"
