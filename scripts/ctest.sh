#!/usr/bin/env bash
# Runs one build's tests with CTest, as scripts/test.sh does: the CPU-bound tests one per core,
# the tests that run in real time (emulators, servers, browsers, mpirun) beside them, each test
# with the limit its CMakeLists gives it (cmake/ForestpilotTargets.cmake), the longest first.
# Writes BUILD/ctest-junit.xml, which scripts/test_summary.py reads.
# Usage: scripts/ctest.sh BUILD [ctest options...]     e.g. scripts/ctest.sh build -L realtime
set -euo pipefail
cd "$(dirname "$0")/.."
dir="${1:?usage: scripts/ctest.sh BUILD [ctest options...]}"
shift
[ -f "$dir/CTestTestfile.cmake" ] || { echo "error: $dir is not a configured build; run scripts/build.sh --dir $dir first" >&2; exit 2; }
cores=$(nproc)
realtime=3  # real-time tests at once: each needs a little CPU at its own pace
spec="$dir/ctest-resources.json"
cat > "$spec" <<JSON
{"version": {"major": 1, "minor": 0},
 "local": [{"cores": [{"id": "0", "slots": $cores}], "realtime": [{"id": "0", "slots": $realtime}]}]}
JSON
ctest --test-dir "$dir" --output-on-failure --parallel $((cores + realtime)) \
  --resource-spec-file "$PWD/$spec" --output-junit ctest-junit.xml "$@"
