#!/usr/bin/env bash
# deploy/run.sh [SCENARIO] [sprr_launch options...]
#
# Installs what is missing, builds, and runs a scenario of the distributed stack: the referee
# and one process per drone over Fast DDS (sprr_launch). Leaves runs/<name>-<time>/ with the
# scenario, per-drone CSV logs, the referee's events, summary.json and PNG plots, and points
# runs/latest at it. The default scenario is deploy/scenarios/default.yaml.
# Exit code: sprr_launch's (0 captured, 1 not captured, 2 bad input, 3 a process crashed).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
scenario=${1:-$root/deploy/scenarios/default.yaml}
shift || true
if [[ ! -f "$scenario" ]]; then
  echo "run.sh: $scenario: no such scenario file" >&2
  exit 2
fi

"$root/deploy/install-deps.sh"
"$root/deploy/build.sh"
bin=${BUILD_DIR:-$root/build}/bin

name=$(sed -n 's/^name:[[:space:]]*\([A-Za-z0-9_-]*\).*/\1/p' "$scenario" | head -n 1)
out="$root/runs/${name:-run}-$(date +%Y%m%d-%H%M%S)"
mkdir -p "$root/runs"
status=0
"$bin/sprr_launch" "$scenario" --out "$out" "$@" || status=$?
if [[ -d "$out" ]]; then
  ln -sfn "$(basename "$out")" "$root/runs/latest"
  /usr/bin/python3 "$root/deploy/plot_run.py" "$out" || echo "run.sh: plotting failed" >&2
  echo "plots in $out/plots (runs/latest)"
fi
exit "$status"
