#!/usr/bin/env bash
# Configures and builds forestpilot (Release) in build/, installing dependencies first.
# Usage: scripts/build.sh [extra cmake args...]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-debian.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DFORESTPILOT_WERROR=ON "$@" >/dev/null
cmake --build build --parallel "$(nproc)"
