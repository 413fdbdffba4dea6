#!/usr/bin/env bash
# deploy/run.sh [SCENARIO] [sprr_launch options...]
#
# Installs what is missing, builds, and runs a scenario of the distributed stack: the referee
# and one process per drone over Fast DDS (sprr_launch). Leaves runs/<name>-<time>/ with the
# scenario, per-drone CSV logs, the referee's events, summary.json and PNG plots, and points
# runs/latest at it; --out DIR puts the run in DIR instead (runs/latest is left alone). The
# default scenario is deploy/scenarios/default.yaml.
# Exit code: sprr_launch's (0 captured, 1 not captured, 2 bad input, 3 a process crashed).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
scenario=$root/deploy/scenarios/default.yaml
if [[ $# -gt 0 && "$1" != -* ]]; then
  scenario=$1
  shift
fi
if [[ ! -f "$scenario" ]]; then
  echo "run.sh: $scenario: no such scenario file" >&2
  exit 2
fi

"$root/deploy/install-deps.sh"
"$root/deploy/build.sh"
bin=${BUILD_DIR:-$root/build}/bin

# The run folder: --out DIR (or --out=DIR) if given, else runs/<name>-<time>, which runs/latest
# then points at.
out=""
launch_args=()
while (($#)); do
  case "$1" in
    --out)
      [[ $# -ge 2 ]] || { echo "run.sh: --out needs a folder" >&2; exit 2; }
      out=$2
      shift 2
      ;;
    --out=*)
      out=${1#--out=}
      [[ -n "$out" ]] || { echo "run.sh: --out needs a folder" >&2; exit 2; }
      shift
      ;;
    *)
      launch_args+=("$1")
      shift
      ;;
  esac
done
in_runs=0
if [[ -z "$out" ]]; then
  name=$(sed -n 's/^name:[[:space:]]*\([A-Za-z0-9_-]*\).*/\1/p' "$scenario" | head -n 1)
  out="$root/runs/${name:-run}-$(date +%Y%m%d-%H%M%S)"
  mkdir -p "$root/runs"
  in_runs=1
fi
status=0
"$bin/sprr_launch" "$scenario" --out "$out" ${launch_args[@]+"${launch_args[@]}"} || status=$?
# Exit code 2 is a refusal before anything ran: a folder given with --out may hold an older run.
if [[ "$status" -ne 2 && -d "$out" ]]; then
  if ((in_runs)); then
    ln -sfn "$(basename "$out")" "$root/runs/latest"
  fi
  /usr/bin/python3 "$root/deploy/plot_run.py" "$out" || echo "run.sh: plotting failed" >&2
  echo "plots in $out/plots$( ((in_runs)) && echo " (runs/latest)")"
fi
exit "$status"
