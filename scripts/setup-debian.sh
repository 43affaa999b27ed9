#!/usr/bin/env bash
# Installs forestpilot's build and run dependencies from Debian 12 packages, only those missing.
# Safe to run again: it does nothing when everything is installed. Uses sudo when not root.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git ccache
  libopencv-dev libopencv-contrib-dev
  libeigen3-dev libopenblas-dev libsqlite3-dev sqlite3 libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev
  libboost-dev libgtest-dev libgmock-dev libbenchmark-dev
  libavcodec-dev libavutil-dev libswscale-dev
  libcpp-httplib-dev
  chromium chromium-driver python3-selenium python3-pil
  clang libclang-rt-14-dev
  clang-format python3
  dpkg-dev file
  pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib
  libopenmpi-dev openmpi-bin
  libxgboost-dev
  libtorch-dev python3-torch
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null 2>&1; then
    echo "error: missing packages (${missing[*]}) and not root; run this script as root or install sudo" >&2
    exit 1
  fi
  sudo="sudo"
fi
echo "forestpilot: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
