#!/usr/bin/env bash
# Builds the protocol fuzz targets (fuzz/*_fuzzer.cpp) with clang, libFuzzer, AddressSanitizer and
# UndefinedBehaviorSanitizer in build-fuzz/, and runs each from its seed corpus (fuzz/corpus/T/)
# for N executions. Fails on the first crash, leak, sanitizer report or broken round trip; the
# input that failed is left in build-fuzz/ as crash-*, to be replayed with build-fuzz/T FILE.
# Usage: scripts/fuzz.sh [--runs N] [--target T]...   (default: 1000000 runs, every target)
# The targets compile the protocol sources directly: they need neither CMake nor OpenCV.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=1000000
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --target) targets+=("$2"); shift 2 ;;
    *) echo "usage: scripts/fuzz.sh [--runs N] [--target T]..." >&2; exit 2 ;;
  esac
done
all=(navdata pave at_packet tello_state tello_reply pcap mavlink mavlink_log rtp_h264)
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")

# the protocol source each target needs
sources_of() {
  case "$1" in
    navdata|pave|at_packet) echo src/forestpilot/drivers/ardrone2_protocol.cpp ;;
    tello_state|tello_reply) echo src/forestpilot/drivers/tello_protocol.cpp ;;
    pcap) echo src/forestpilot/drivers/capture.cpp ;;
    mavlink) echo src/forestpilot/drivers/mavlink_protocol.cpp ;;
    mavlink_log) echo src/forestpilot/drivers/mavlink_log.cpp src/forestpilot/drivers/mavlink_protocol.cpp ;;
    rtp_h264) echo src/forestpilot/drivers/rtp_h264.cpp ;;
    *) echo "error: unknown fuzz target '$1'; the targets are: ${all[*]}" >&2; return 1 ;;
  esac
}

mkdir -p build-fuzz
flags=(-std=c++20 -O1 -g -fno-omit-frame-pointer -Isrc -Ifuzz
       -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
for t in "${targets[@]}"; do
  src=$(sources_of "$t")
  out=build-fuzz/${t}_fuzzer
  if [ ! -x "$out" ] || [ -n "$(find fuzz/${t}_fuzzer.cpp fuzz/fuzz_check.hpp $src \
       src/forestpilot/drivers/*_protocol.hpp src/forestpilot/drivers/mavlink_log.hpp src/forestpilot/drivers/capture.hpp src/forestpilot/drivers/rtp_h264.hpp -newer "$out" 2>/dev/null)" ]; then
    echo "== building $out"
    # shellcheck disable=SC2086
    clang++ "${flags[@]}" "fuzz/${t}_fuzzer.cpp" $src -o "$out"
  fi
done
for t in "${targets[@]}"; do
  # new inputs go to build-fuzz/corpus/T; the checked-in seeds stay as they are
  mkdir -p "build-fuzz/corpus/$t"
  echo "== fuzzing $t for $runs runs"
  start=$(date +%s)
  (cd build-fuzz && "./${t}_fuzzer" -runs="$runs" -max_len=8192 -print_final_stats=1 \
     "corpus/$t" "../fuzz/corpus/$t" 2>"$t.log") || {
    tail -n 40 "build-fuzz/$t.log" >&2
    echo "error: fuzz target $t failed; the input is in build-fuzz/ (crash-*)" >&2
    exit 1
  }
  cov=$(grep -o 'cov: [0-9]*' "build-fuzz/$t.log" | tail -1)
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "build-fuzz/$t.log" | grep -o '[0-9]*$')
  echo "   $t: $execs executions in $(( $(date +%s) - start )) s, $cov"
done
