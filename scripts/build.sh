#!/usr/bin/env bash
# Configures and builds forestpilot (Release) in build/, installing dependencies first.
# Usage: scripts/build.sh [--sanitize] [--no-bench] [--dir DIR] [--target TARGET]... [extra cmake args...]
#   --sanitize       the sanitizer build instead: AddressSanitizer, UndefinedBehaviorSanitizer and
#                    assertions on, no benchmarks, in build-asan/ (scripts/sanitize.sh tests it)
#   --dir DIR        build directory instead of build/ (or build-asan/)
#   --no-bench       every target but the benchmarks (the test command's build)
#   --target TARGET  build only TARGET and what it needs (repeatable); default: every target and
#                    the benchmarks (bench/, the target `benchmarks`)
# Compiles through ccache when it is installed (scripts/setup-debian.sh installs it). Its cache lives
# outside the clone ($CCACHE_DIR, by default ~/.cache/ccache), and paths are taken relative to the
# clone, so that a later clone at the same path on the same machine (CI's next run) reuses what an
# earlier one compiled (a precompiled header records its absolute path: elsewhere it compiles anew).
set -euo pipefail
cd "$(dirname "$0")/.."
dir=""
targets=()
bench=yes
config=(-DCMAKE_BUILD_TYPE=Release)
while [ $# -gt 0 ]; do
  case "$1" in
    --sanitize)
      config=(-DCMAKE_BUILD_TYPE=Debug -DFORESTPILOT_SANITIZE=ON -DFORESTPILOT_BUILD_BENCH=OFF)
      bench=no
      [ -n "$dir" ] || dir=build-asan
      shift ;;
    --no-bench) bench=no; shift ;;
    --dir) dir="$2"; shift 2 ;;
    --target) targets+=(--target "$2"); shift 2 ;;
    *) break ;;
  esac
done
[ -n "$dir" ] || dir=build
scripts/setup-debian.sh
launcher=()
if command -v ccache >/dev/null 2>&1; then
  export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
  export CCACHE_BASEDIR="$PWD"
  # the precompiled headers (cmake/ForestpilotTargets.cmake) are hashed by their contents
  export CCACHE_SLOPPINESS="pch_defines,time_macros,include_file_mtime,include_file_ctime"
  export CCACHE_MAXSIZE="${CCACHE_MAXSIZE:-8G}"
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
# room for the objects and precompiled headers (and ccache's copies): a low bound. On a clean clone
# (2026-12-25) the test command's build/ took 1842 MB and ccache 343 MB more, build-asan/ 2828 MB
# and ccache about 190 MB more
if [ "${config[0]}" = -DCMAKE_BUILD_TYPE=Release ]; then need=1500; else need=2500; fi
scripts/check-disk.sh "$dir" "$need" "the build in $dir/"
cmake -S . -B "$dir" -G Ninja "${config[@]}" -DFORESTPILOT_WERROR=ON "${launcher[@]}" "$@" >/dev/null
[ ${#targets[@]} -gt 0 ] || [ "$bench" = no ] || targets=(--target all --target benchmarks)
cmake --build "$dir" --parallel "$(nproc)" "${targets[@]}"
