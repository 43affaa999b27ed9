#!/usr/bin/env bash
# Every test again under AddressSanitizer, UndefinedBehaviorSanitizer and assertions (build-asan/,
# `scripts/build.sh --sanitize`), the long statistical ones at their small scale
# (tests/support/test_scale.hpp): the whole suite of scripts/test.sh's Release run.
# CI runs it after the test command (.ci/run). Ends with its wall time and its ten slowest tests.
# Usage: scripts/sanitize.sh [ctest options...]     e.g. scripts/sanitize.sh -L field
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
rm -f build-asan/ctest-junit.xml
trap 'python3 scripts/test_summary.py --title "sanitizer run" "$start" build-asan' EXIT
scripts/build.sh --sanitize
scripts/ctest.sh build-asan "$@"
