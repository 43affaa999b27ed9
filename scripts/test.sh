#!/usr/bin/env bash
# Builds forestpilot (every target but the benchmarks, which CI builds after this) and runs every
# test (unit, integration, command line) with CTest in the Release build (build/); then, under
# AddressSanitizer, UndefinedBehaviorSanitizer and assertions (build-asan/), the tests of the
# layers whose code reads bytes from outside the program with hand-written indexing: the drones'
# protocols and video (drivers) and recordings on disk (data); and a short fuzz run of the protocol
# parsers (clang, libFuzzer) in build-fuzz/. Ends with its wall time and the ten slowest tests,
# whether it passed or not.
# The whole suite under the sanitizers, the per-pixel kernels of vision among them, is
# scripts/sanitize.sh, which CI runs after this (.ci/run): its build alone is 20 min of compiler
# time on 2 cores, which the 20 min of this command cannot hold beside the Release build and tests.
# Long statistical tests run at a short scale in Release and at a small one under the sanitizers;
# the measurements that take minutes by nature are in scripts/measure.sh.
# The sanitizer build compiles while the Release tests run, at the lowest priority (nice 19): the
# tests take the cores first (the real-time ones at normal priority, the CPU-bound ones at nice 10,
# cmake/ForestpilotTargets.cmake), and the compiler takes what they leave while they wait on
# emulators, servers and browsers. Its output is in build-asan/build.log.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
rm -f build/ctest-junit.xml build-asan/ctest-junit.xml
asan_build=""
fuzz_run=""
finish() {
  [ -z "$asan_build" ] || kill -- -"$asan_build" 2>/dev/null || true
  [ -z "$fuzz_run" ] || kill -- -"$fuzz_run" 2>/dev/null || true
  python3 scripts/test_summary.py "$start" build build-asan
}
trap finish EXIT

scripts/build.sh --no-bench  # .ci/run builds the benchmarks after this
scripts/check-format.sh

# The layers tested under the sanitizers here: their test programs, and their tests by label.
sanitized=(drivers data)
sanitized_targets=()
for layer in "${sanitized[@]}"; do sanitized_targets+=(--target "${layer}_tests"); done
sanitized_labels="^($(IFS='|'; echo "${sanitized[*]}"))(-|$)"

# Their sanitizer build, and beside it a short run of every protocol fuzz target from its seed
# corpus (scripts/fuzz.sh for the full one; its targets need nothing of the CMake build, and its
# clang builds and runs take one core at a time: beside the Release tests they use what those
# leave, after them they would leave a core idle). Each in a process group of its own (set -m),
# so that a failure anywhere stops all of it.
mkdir -p build-asan build-fuzz
set -m
nice -n 19 scripts/build.sh --sanitize "${sanitized_targets[@]}" >build-asan/build.log 2>&1 &
asan_build=$!
nice -n 19 scripts/fuzz.sh --runs 20000 >build-fuzz/run.log 2>&1 &
fuzz_run=$!
set +m
scripts/ctest.sh build

# waits for background job $2 (named $1, its output in $3); stops the command if it failed
wait_for() {
  if ! wait "$2"; then
    tail -n 40 "$3"
    echo "error: the $1 failed; the whole output is in $3" >&2
    exit 1
  fi
  tail -n 8 "$3"
}
echo "== waiting for the fuzz run (build-fuzz/run.log) and the sanitizer build (build-asan/build.log)"
wait_for "fuzz run" "$fuzz_run" build-fuzz/run.log
fuzz_run=""
wait_for "sanitizer build" "$asan_build" build-asan/build.log
asan_build=""
echo "== the sanitizer build and the fuzz run are done ($(( $(date +%s) - start )) s since the start)"
scripts/ctest.sh build-asan -L "$sanitized_labels"
