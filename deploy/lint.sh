#!/usr/bin/env bash
# deploy/lint.sh [BUILD_DIR]
#
# The project's own rules, checked on its own files only (deploy/test.sh runs this before ctest):
#   1. agents/ rooms (agents/README.md): a file of agents/<room>/ (and its tests in
#      tests/agents/<room>/) includes headers of its own room and the rooms below it only:
#        core   <- nothing of agents/
#        config <- core
#        sim, net, launch <- core, config (never each other)
#   2. only agents/net (its tests, the benchmark's DDS stage, the wire fuzzer, and
#      tests/outside_drone, which is another team's program) includes Fast DDS or the generated
#      IDL types;
#   3. clang-tidy with the checks of .clang-tidy on every library and main source (not the
#      tests: they are compiled with the same -Werror warnings, and linting them would double
#      the time), using BUILD_DIR/compile_commands.json (default build/).
# Prints every violation; exits 1 if there is one, 2 if clang-tidy or the build folder is
# missing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
cd "$root"
failed=0

allowed() {  # the rooms a room may include
  case "$1" in
    core) echo "core" ;;
    config) echo "core config" ;;
    sim | net | launch) echo "core config $1" ;;
  esac
}
for room in core config sim net launch; do
  ok=$(allowed "$room")
  for dir in "agents/$room" "tests/agents/$room"; do
    [[ -d "$dir" ]] || continue
    while IFS= read -r hit; do
      used=$(sed -E 's|.*"sprr/agents/([a-z_]+)/.*|\1|' <<<"${hit#*:*:}")
      if [[ " $ok " != *" $used "* ]]; then
        echo "lint: $hit: agents/$room may not include agents/$used (agents/README.md)"
        failed=1
      fi
    done < <(grep -rnE '#include "sprr/agents/[a-z_]+/' "$dir" || true)
  done
done

while IFS= read -r hit; do
  echo "lint: $hit: only agents/net may include Fast DDS or the IDL types"
  failed=1
done < <(grep -rnE '#include [<"](fastdds|fastrtps|fastcdr)/|#include [<"]sprr_msgs' \
           agents perception planner dynamics tests \
           --include=*.h --include=*.cpp |
         grep -vE '^(agents/net|tests/agents/net|tests/bench|tests/fuzz|tests/outside_drone)/' || true)

command -v clang-tidy >/dev/null || { echo "lint: clang-tidy not found (deploy/install-deps.sh installs it)" >&2; exit 2; }
[[ -f "$build/compile_commands.json" ]] || { echo "lint: $build/compile_commands.json missing: build first" >&2; exit 2; }
mapfile -t sources < <(git ls-files 'agents/*.cpp' 'planner/*.cpp' 'perception/*.cpp' 'dynamics/*.cpp')
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! printf '%s\n' "${sources[@]}" |
     xargs -P "$(nproc)" -n 4 clang-tidy -p "$build" --quiet >"$log" 2>&1; then
  grep -E 'error:|warning:' "$log" | sed 's/^/lint: /' || cat "$log"
  failed=1
fi
echo "lint: ${#sources[@]} sources, $( [[ $failed == 0 ]] && echo clean || echo 'findings above')"
exit "$failed"
