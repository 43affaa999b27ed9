#!/usr/bin/env bash
# Builds forestpilot's Debian packages into dist/: forestpilot (the command line),
# libforestpilot-dev (the C++ library and its CMake package) and python3-forestpilot (the Python
# module). With --install, installs them with apt (which pulls their dependencies) and runs the
# main job from PATH:
#     forestpilot --version && forestpilot reproduce --quick --out runs/package-check
# Usage: scripts/package.sh [--install]
set -euo pipefail
cd "$(dirname "$0")/.."
install=0
case "${1:-}" in
  --install) install=1 ;;
  "") ;;
  *) echo "usage: scripts/package.sh [--install]" >&2; exit 2 ;;
esac
scripts/build.sh --dir build-package -DFORESTPILOT_BUILD_TESTS=OFF -DFORESTPILOT_BUILD_BENCH=OFF
rm -rf dist
cpack --config build-package/CPackConfig.cmake -B dist >/dev/null
rm -rf dist/_CPack_Packages
ls -1 dist/*.deb
if [ $install = 1 ]; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo=sudo
  $sudo apt-get install -y ./dist/*.deb
  command -v forestpilot
  forestpilot --version
  forestpilot reproduce --quick --out runs/package-check
fi
