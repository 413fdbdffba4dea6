#!/usr/bin/env bash
# deploy/export-mcap.sh RUN_FOLDER [OUT.mcap]
#
# Writes the run as an MCAP file (default RUN_FOLDER/run.mcap) that Foxglove opens with nothing
# else installed: the map, Q, every drone's poses and frames, its regions with the shared faces,
# trajectories and goals, the referee's series for the Plot panel and the capture as a log
# event, all as JSON with Foxglove's schemas (deploy/viewer/tools/export-mcap.mjs lists them).
# Exit code: 0 done, 1 the run cannot be exported (the message names the file), 2 bad usage.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [[ $# -lt 1 || $# -gt 2 || "$1" == -h || "$1" == --help ]]; then
  sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'
  [[ $# -ge 1 && ( "$1" == -h || "$1" == --help ) ]] && exit 0 || exit 2
fi
[[ -d "$1" ]] || { echo "export-mcap.sh: $1: no such run folder" >&2; exit 2; }
"$root/deploy/viewer/npm-ci.sh"
exec node "$root/deploy/viewer/tools/export-mcap.mjs" "$@"
