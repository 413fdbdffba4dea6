#!/usr/bin/env bash
# Installs the viewer's npm packages (deploy/viewer/package-lock.json, committed) with `npm ci`,
# unless node_modules already holds exactly that lock file's packages. install-deps.sh,
# view.sh and export-mcap.sh call it.
set -euo pipefail
viewer=$(cd "$(dirname "$0")" && pwd)
stamp=$viewer/node_modules/.sprr-package-lock.json
if [[ -f "$stamp" ]] && cmp -s "$stamp" "$viewer/package-lock.json"; then
  exit 0
fi
command -v npm >/dev/null || { echo "npm-ci: npm is not installed (deploy/install-deps.sh installs it)" >&2; exit 1; }
echo "npm-ci: installing the viewer's packages from deploy/viewer/package-lock.json"
(cd "$viewer" && npm ci --no-audit --no-fund --loglevel=error)
cp "$viewer/package-lock.json" "$stamp"
