#!/usr/bin/env bash
# Configures and builds forestpilot (Release) in build/, installing dependencies first.
# Usage: scripts/build.sh [--dir DIR] [--target TARGET]... [extra cmake args...]
#   --dir DIR        build directory instead of build/
#   --target TARGET  build only TARGET and what it needs (repeatable); default: every target
set -euo pipefail
cd "$(dirname "$0")/.."
dir=build
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --dir) dir="$2"; shift 2 ;;
    --target) targets+=(--target "$2"); shift 2 ;;
    *) break ;;
  esac
done
scripts/setup-debian.sh
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFORESTPILOT_WERROR=ON "$@" >/dev/null
cmake --build "$dir" --parallel "$(nproc)" "${targets[@]}"
