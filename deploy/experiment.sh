#!/usr/bin/env bash
# deploy/experiment.sh exp1|exp2 [options]
#
# Runs one experiment of the paper's section V with the batch runner build/bin/sprr_sim, then
# deploy/experiment_report.py on its output: summary.json, the figures and a Markdown table.
#   exp1  SPRR pursuers against the GP, MCP and PFP evaders and our two look-ahead evaders
#         (Fig. 4)
#         sprr_sim --method sprr --policy gp,mcp,pfp,lookahead,cover
#   exp2  SPRR, B-ECBVC and BVC-G against the MCP evader, same seeded starts (Figs. 5 and 6)
#         sprr_sim --method sprr,b_ecbvc,bvc_g --policy mcp
#
# Options (each also as --option=VALUE):
#   --trials N      trials per (method, policy) pair; default 100
#   --fidelity F    kinematic, trajectory or full; default full
#   --map FILE      a .pcd map; default sprr_sim's own
#   --pursuers N[,N...]  team sizes, e.g. 4,8,12,16 (a table per size); default sprr_sim's own
#   --policy LIST   evader policies instead of the experiment's (gp,mcp,pfp,lookahead,cover)
#   --method LIST   exp2: pursuer methods instead of sprr,b_ecbvc,bvc_g (sprr first, the
#                   reference of the paired comparison)
#   --map-seed S    seed of the generated map; default sprr_sim's own (1)
#   --pillars N, --boxes N, --walls N
#                   obstacle counts of the generated map; default sprr_sim's own
#   --threads T     default sprr_sim's own
#   --seed0 S       start seed of trial 0 (trial k uses S + k); default sprr_sim's own
#   --t-limit S     time limit of a trial (s); default sprr_sim's own
#   --out DIR       default runs/<exp>-<fidelity>-<YYYYmmdd-HHMMSS>
#   -h, --help      this text
#
# Environment:
#   BUILD_DIR=DIR       the build folder (default build/); sprr_sim is DIR/bin/sprr_sim
#   SPRR_SKIP_BUILD=1   skip deploy/install-deps.sh and deploy/build.sh and use the binary
#                       already in BUILD_DIR (the ctest runs the script this way)
#   SPRR_NO_LATEST=1    do not point runs/latest-<exp> at the output folder
#
# Leaves in the output folder sprr_sim's trials.csv, history/ and sim.json, and the report's
# summary.json, summary.md and figures/; points runs/latest-exp1 (or -exp2) at it and prints
# the table. Exit status: 0; 2 for bad options; otherwise that of the step that failed.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
me=experiment.sh
EXIT_USAGE=2

# The help is the comment block at the top of this file.
usage() { awk 'NR == 1 { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$0"; }
fail_usage() {
  echo "$me: $1 (see --help)" >&2
  exit "$EXIT_USAGE"
}

for arg in "$@"; do
  if [[ "$arg" == "-h" || "$arg" == "--help" ]]; then
    usage
    exit 0
  fi
done

[[ $# -ge 1 ]] || fail_usage "missing the experiment, exp1 or exp2"
experiment=$1
shift
case "$experiment" in
  exp1) methods=sprr; policies=gp,mcp,pfp,lookahead,cover; trials=100 ;;
  exp2) methods=sprr,b_ecbvc,bvc_g; policies=mcp; trials=100 ;;
  *) fail_usage "unknown experiment '$experiment', expected exp1 or exp2" ;;
esac
fidelity=full
out=
passthrough=()

while [[ $# -gt 0 ]]; do
  option=$1
  shift
  value=
  has_value=false
  if [[ "$option" == --*=* ]]; then
    value=${option#*=}
    option=${option%%=*}
    has_value=true
  fi
  case "$option" in
    --trials | --fidelity | --map | --pursuers | --threads | --seed0 | --t-limit | --out | \
      --policy | --method | --map-seed | --pillars | --boxes | --walls) ;;
    *) fail_usage "unknown option or argument '$option'" ;;
  esac
  if ! $has_value; then
    [[ $# -gt 0 ]] || fail_usage "option $option needs a value"
    value=$1
    shift
  fi
  [[ -n "$value" ]] || fail_usage "option $option needs a value"
  case "$option" in
    --trials)
      [[ "$value" =~ ^[1-9][0-9]*$ ]] || fail_usage "--trials '$value' is not a positive integer"
      trials=$value ;;
    --fidelity)
      case "$value" in
        kinematic | trajectory | full) fidelity=$value ;;
        *) fail_usage "--fidelity '$value' is not kinematic, trajectory or full" ;;
      esac ;;
    --map)
      [[ -f "$value" ]] || fail_usage "--map '$value': no such file"
      passthrough+=(--map "$(cd "$(dirname "$value")" && pwd)/$(basename "$value")") ;;
    --pursuers)
      [[ "$value" =~ ^[1-9][0-9]*(,[1-9][0-9]*)*$ ]] ||
        fail_usage "--pursuers '$value' is not a comma-separated list of positive integers"
      passthrough+=("$option" "$value") ;;
    --threads)
      [[ "$value" =~ ^[1-9][0-9]*$ ]] || fail_usage "$option '$value' is not a positive integer"
      passthrough+=("$option" "$value") ;;
    --map-seed | --pillars | --boxes | --walls)
      [[ "$value" =~ ^[0-9]+$ ]] || fail_usage "$option '$value' is not a non-negative integer"
      passthrough+=("$option" "$value") ;;
    --policy)
      [[ "$value" =~ ^[a-z_-]+(,[a-z_-]+)*$ ]] || fail_usage "--policy '$value' is not a list of names"
      policies=$value ;;
    --method)
      [[ "$value" =~ ^[a-z_-]+(,[a-z_-]+)*$ ]] || fail_usage "--method '$value' is not a list of names"
      [[ "$experiment" == exp2 ]] || fail_usage "--method: exp1 reports SPRR's rows only; use exp2"
      methods=$value ;;
    --seed0)
      [[ "$value" =~ ^[0-9]+$ ]] || fail_usage "--seed0 '$value' is not a non-negative integer"
      passthrough+=(--seed0 "$value") ;;
    --t-limit)
      [[ "$value" =~ ^[0-9]+([.][0-9]+)?$ ]] ||
        fail_usage "--t-limit '$value' is not a number of seconds"
      passthrough+=(--t-limit "$value") ;;
    --out) out=$value ;;
  esac
done

runs="$root/runs"
if [[ -z "$out" ]]; then
  out="$runs/$experiment-$fidelity-$(date +%Y%m%d-%H%M%S)"
fi
mkdir -p "$out"
out=$(cd "$out" && pwd)
if [[ -e "$out/trials.csv" ]]; then
  echo "$me: $out already holds a trials.csv; sprr_sim will overwrite it" >&2
fi

if [[ "${SPRR_SKIP_BUILD:-0}" != "1" ]]; then
  "$root/deploy/install-deps.sh"
  "$root/deploy/build.sh"
fi
sim=${BUILD_DIR:-$root/build}/bin/sprr_sim
if [[ ! -x "$sim" ]]; then
  echo "$me: $sim: no such executable (build it, or set BUILD_DIR)" >&2
  exit 1
fi

command=("$sim" --fidelity "$fidelity" --method "$methods" --policy "$policies"
         --trials "$trials" ${passthrough[@]+"${passthrough[@]}"} --out "$out")
echo "$me: ${command[*]}"
status=0
"${command[@]}" || status=$?
if [[ $status -ne 0 ]]; then
  echo "$me: sprr_sim exited with status $status; no report" >&2
  exit "$status"
fi

# The table goes to stdout (and summary.md); the report's warnings go to stderr.
/usr/bin/python3 "$root/deploy/experiment_report.py" "$out" "$experiment"

if [[ "${SPRR_NO_LATEST:-0}" != "1" ]]; then
  mkdir -p "$runs"
  link="$runs/latest-$experiment"
  if [[ -e "$link" && ! -L "$link" ]]; then
    echo "$me: $link exists and is not a symbolic link; left alone" >&2
  else
    target=$out
    [[ "$(dirname "$out")" == "$runs" ]] && target=$(basename "$out")
    ln -sfn "$target" "$link"
    echo "$me: results in $out (runs/latest-$experiment)"
  fi
else
  echo "$me: results in $out"
fi
