#!/usr/bin/env bash
# Builds forestpilot and runs every test (unit, integration, command line) with CTest: first the
# Release build in build/, then the same tests built with AddressSanitizer, UndefinedBehaviorSanitizer
# and assertions on in build-asan/ (no benchmarks there). Between the two, a short fuzz run of the
# protocol parsers (clang, libFuzzer) in build-fuzz/. Ends with its wall time and the ten slowest
# tests, whether it passed or not.
# Long statistical tests run at full scale in Release and at a small one under the sanitizers;
# the measurements that take minutes by nature are in scripts/measure.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
rm -f build/ctest-junit.xml build-asan/ctest-junit.xml
trap 'python3 scripts/test_summary.py "$start" build build-asan' EXIT

scripts/build.sh
scripts/check-format.sh
scripts/ctest.sh build
# a short run of every protocol fuzz target from its seed corpus (scripts/fuzz.sh for the full one)
scripts/fuzz.sh --runs 20000

scripts/build.sh --dir build-asan -DCMAKE_BUILD_TYPE=Debug -DFORESTPILOT_SANITIZE=ON \
  -DFORESTPILOT_BUILD_BENCH=OFF
scripts/ctest.sh build-asan
