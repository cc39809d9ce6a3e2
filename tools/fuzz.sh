#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (build-fuzz/) and runs each for SECONDS (default 60).
# The seed corpora are fuzz/corpus/<name>/; new inputs go to build-fuzz/corpus/<name>/ (not committed).
# A crash, leak, timeout (> 10 s for one input) or sanitizer report fails the run; the input is left in
# build-fuzz/artifacts/ — add it to the tests as a regression case.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
build=$(pwd)/${FUZZ_BUILD:-build-fuzz}   # absolute: a target may change its working directory
# A tree already configured with the fuzzers (CI's sanitizer tree, which also holds the tests) is reused as it is.
if ! grep -q '^MAGHEAD_BUILD_FUZZERS:BOOL=ON' "$build/CMakeCache.txt" 2>/dev/null; then
  CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMAGHEAD_BUILD_FUZZERS=ON \
    -DMAGHEAD_BUILD_TESTS=OFF >/dev/null
fi
cmake --build "$build" -j "$(nproc)"
mkdir -p "$build/artifacts"
status=0
for exe in "$build"/fuzz/fuzz_*; do
  [ -x "$exe" ] || continue
  name=$(basename "$exe"); name=${name#fuzz_}
  mkdir -p "$build/corpus/$name"
  seeds=$(pwd)/fuzz/corpus/$name
  [ -d "$seeds" ] || seeds=
  echo "--- fuzz_$name for ${seconds}s"
  if ! "$exe" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$build/artifacts/${name}-" "$build/corpus/$name" $seeds >"$build/fuzz_$name.log" 2>&1; then
    echo "FINDING in fuzz_$name: see $build/fuzz_$name.log"; tail -30 "$build/fuzz_$name.log"; status=1
  fi
  grep -E '^stat::number_of_executed_units|^stat::average_exec_per_sec' "$build/fuzz_$name.log" | tr '\n' ' ' || true; echo
done
exit $status
