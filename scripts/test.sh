#!/usr/bin/env bash
# Builds forestpilot (every target but the benchmarks, which CI builds after this) and runs every
# test (unit, integration, command line) with CTest in the Release build (build/), and beside it a
# short fuzz run of the protocol parsers (clang, libFuzzer) in build-fuzz/. Ends with its wall time
# and the ten slowest tests, whether it passed or not.
# The whole suite under AddressSanitizer, UndefinedBehaviorSanitizer and assertions is
# scripts/sanitize.sh, which CI runs after this (.ci/run): its build alone is 20 min of compiler
# time on 2 cores, which the 20 min of this command cannot hold beside the Release build and tests.
# Long statistical tests run at a short scale in Release and at a small one under the sanitizers;
# the measurements that take minutes by nature are in scripts/measure.sh.
# The fuzz run builds and fuzzes while the Release tests run, at the lowest priority (nice 19): the
# tests take the cores first (the real-time ones at normal priority, the CPU-bound ones at nice 10,
# cmake/ForestpilotTargets.cmake), and the fuzzer takes what they leave while they wait on
# emulators, servers and browsers. Its output is in build-fuzz/run.log.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
rm -f build/ctest-junit.xml
fuzz_run=""
finish() {
  [ -z "$fuzz_run" ] || kill -- -"$fuzz_run" 2>/dev/null || true
  python3 scripts/test_summary.py "$start" build
}
trap finish EXIT

scripts/build.sh --no-bench  # .ci/run builds the benchmarks after this
scripts/check-format.sh

# A short run of every protocol fuzz target from its seed corpus (scripts/fuzz.sh for the full
# one; its targets need nothing of the CMake build), in a process group of its own (set -m), so
# that a failure anywhere stops all of it.
mkdir -p build-fuzz
set -m
nice -n 19 scripts/fuzz.sh --runs 20000 >build-fuzz/run.log 2>&1 &
fuzz_run=$!
set +m
# the tests' recordings, policies, browser profiles and servers' files (at most 144 MB at once in
# /tmp on a clean clone, 2026-12-25, read every 30 s: a low bound)
scripts/check-disk.sh "${TMPDIR:-/tmp}" 150 "the tests' temporary files"
scripts/ctest.sh build

echo "== waiting for the fuzz run (build-fuzz/run.log)"
if ! wait "$fuzz_run"; then
  tail -n 40 build-fuzz/run.log
  echo "error: the fuzz run failed; the whole output is in build-fuzz/run.log" >&2
  exit 1
fi
fuzz_run=""
tail -n 8 build-fuzz/run.log
echo "== the fuzz run is done ($(( $(date +%s) - start )) s since the start)"
