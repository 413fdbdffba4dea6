#!/usr/bin/env bash
# deploy/faults.sh [deploy/faults.py options...]
#
# The standard fault campaign (README, "Fault campaign"): installs what is missing, builds, then
# runs every case of deploy/faults.py on three simulated hosts (network namespaces; run as root),
# several start seeds each, and prints the table. Leaves runs/faults-<time>/ (or --out DIR) with
# every run folder, campaign.json, campaign.md and campaign.png. --short runs the short campaign
# of deploy/test.sh; --cases a,b and --seeds N choose; --help lists the cases.
# Exit code: 0 every run showed what its case must, 1 one did not, 77 no namespaces here.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'
  echo
  exec /usr/bin/python3 "$root/deploy/faults.py" --help
fi
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh"
exec /usr/bin/python3 "$root/deploy/faults.py" --bin "${BUILD_DIR:-$root/build}/bin" "$@"
