#!/usr/bin/env bash
# Installs the Debian 12 packages this project builds and runs with, and only those that are
# missing, then the replay viewer's npm packages from their committed lock file
# (deploy/viewer/npm-ci.sh). Idempotent: a second run installs nothing. Uses sudo when not run as
# root.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev          # linear algebra everywhere
  libpcl-dev             # PCD map files (perception)
  libceres-dev           # MINCO back end (planner)
  libsundials-dev        # CVODE rigid-body model (dynamics)
  libyaml-cpp-dev        # scenarios and airframes
  libcli11-dev           # command-line parsing of the binaries
  nlohmann-json3-dev     # summary.json and benchmark output
  libgtest-dev libgmock-dev libbenchmark-dev
  libfastrtps-dev fastddsgen fastdds-tools  # the distributed stack (agents)
  python3 python3-matplotlib python3-yaml    # run plots
  iproute2               # network namespaces: multi-host runs and their tests
  nftables               # partition and loss faults inside those namespaces
  clang libclang-rt-14-dev  # libFuzzer and the sanitizers of the fuzz targets (deploy/fuzz.sh)
  clang-tidy             # deploy/lint.sh
  chromium               # the replay viewer's browser tests (headless, puppeteer-core)
)
# Node.js and npm build the replay viewer and export MCAP (deploy/view.sh, export-mcap.sh).
# A machine that already has a node with npm (a newer one, say) keeps it; else Debian's.
if ! command -v npm >/dev/null || ! command -v node >/dev/null; then
  packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || true)
  [ "$status" = "installed" ] || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exec "$(dirname "$0")/viewer/npm-ci.sh"
fi

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo_cmd=(sudo)
fi

echo "install-deps: installing ${missing[*]}"
# A fresh machine has empty package lists.
"${sudo_cmd[@]}" apt-get update -qq
# env inside sudo: sudo resets the environment.
"${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
"$(dirname "$0")/viewer/npm-ci.sh"
