#!/usr/bin/env bash
# Builds forestpilot and runs every test (unit, integration, command line) with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
scripts/check-format.sh
ctest --test-dir build --output-on-failure --parallel "$(nproc)" --timeout 900
