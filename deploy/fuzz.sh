#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/) with clang into build-fuzz/ and runs each for SECONDS
# (default 60): fuzz_pcd (the PCD loader), fuzz_scenario (the scenario loader), fuzz_wire (IDL
# bytes -> conversion -> validation). Each starts from the seed corpus in tests/fuzz/corpus/<name>
# plus what earlier runs kept in build-fuzz/corpus/<name>. A crash, a hang (one input > 10 s),
# a leak, a sanitizer report or a broken invariant is a finding: the input is saved to
# build-fuzz/findings/<name>/ and the script exits 1.
#   deploy/fuzz.sh              60 s each (what deploy/test.sh runs)
#   deploy/fuzz.sh 3600         an hour each
#   deploy/fuzz.sh 600 wire     one target
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(pcd scenario wire)
build_dir=${FUZZ_BUILD_DIR:-$root/build-fuzz}
jobs=${JOBS:-$(nproc)}

command -v clang++ >/dev/null || { echo "fuzz: clang++ not found (deploy/install-deps.sh installs it)" >&2; exit 1; }
cmake -S "$root/tests/fuzz" -B "$build_dir" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >/dev/null
cmake --build "$build_dir" -j "$jobs" --target "${targets[@]/#/fuzz_}"

status=0
for t in "${targets[@]}"; do
  corpus="$build_dir/corpus/$t"
  findings="$build_dir/findings/$t"
  mkdir -p "$corpus" "$findings"
  seeds=("$root/tests/fuzz/corpus/$t")
  [ -d "${seeds[0]}" ] || { echo "fuzz: $t: no seed corpus ${seeds[0]}, starting empty" >&2; seeds=(); }
  echo "fuzz: $t for ${seconds} s"
  # -timeout: one input running longer is a hang; -rss_limit_mb: a memory blow-up is a finding.
  if ! "$build_dir/fuzz_$t" "$corpus" ${seeds[@]+"${seeds[@]}"} -max_total_time="$seconds" \
      -timeout=10 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
      -artifact_prefix="$findings/" >"$build_dir/fuzz_$t.log" 2>&1; then
    echo "fuzz: $t: FINDING (see $build_dir/fuzz_$t.log and $findings/)" >&2
    tail -n 30 "$build_dir/fuzz_$t.log" >&2
    status=1
  else
    grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "$build_dir/fuzz_$t.log" | sed "s/^/fuzz: $t: /"
  fi
done
exit $status
