#!/usr/bin/env bash
# deploy/view.sh RUN_FOLDER
#
# Makes RUN_FOLDER/view/: the 3-D replay page (index.html, built from deploy/viewer with vite)
# and the run's recorded data beside it (run-data.js: referee.json, referee.csv, map_points.csv
# and every drone_<K>_replay.bin). Open RUN_FOLDER/view/index.html in a browser, from file://
# or served by `python3 -m http.server -d RUN_FOLDER/view`; nothing else is needed.
# The page is built once into ${BUILD_DIR:-build}/viewer and rebuilt when its sources change.
# Exit code: 0 done, 1 the run cannot be replayed (the message names the file), 2 bad usage.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [[ $# -ne 1 || "$1" == -h || "$1" == --help ]]; then
  sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'
  [[ $# -eq 1 ]] && exit 0 || exit 2
fi
run=$1
[[ -d "$run" ]] || { echo "view.sh: $run: no such run folder" >&2; exit 2; }
viewer=$root/deploy/viewer
"$viewer/npm-ci.sh"
page=${BUILD_DIR:-$root/build}/viewer
if [[ ! -f "$page/index.html" ]] ||
   [[ -n "$(find "$viewer/index.html" "$viewer/vite.config.js" "$viewer/src" "$viewer/package-lock.json" \
            -newer "$page/index.html" -print -quit)" ]]; then
  (cd "$viewer" && node_modules/.bin/vite build --outDir "$page")
fi
mkdir -p "$run/view"
node "$viewer/tools/pack-run.mjs" "$run" "$run/view/run-data.js"
cp "$page/index.html" "$run/view/index.html"
view=$(cd "$run/view" && pwd)
echo "open file://$view/index.html"
echo "  or: python3 -m http.server -d $view 8000, then http://localhost:8000/"
