#!/usr/bin/env bash
# Builds forestpilot's Debian packages into dist/: forestpilot (the command line),
# libforestpilot-dev (the C++ library and its CMake package) and python3-forestpilot (the Python
# module).
# Usage: scripts/package.sh [--install | --clean-room]
#   --install     then installs them on this machine with apt (which pulls their dependencies)
#                 and runs the main job from PATH: forestpilot reproduce --quick
#   --clean-room  then does the same in a fresh, minimal Debian 12 made by debootstrap (root, and
#                 deb.debian.org reachable): apt pulls every dependency there, the main job runs
#                 from PATH, Python imports the module, and examples/replay_policy builds against
#                 the installed package. Nothing is installed on this machine but debootstrap
#                 itself; the Debian made for the check is removed afterwards.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-}
case "$mode" in
  --install | --clean-room | "") ;;
  *) echo "usage: scripts/package.sh [--install | --clean-room]" >&2; exit 2 ;;
esac
scripts/build.sh --dir build-package -DFORESTPILOT_BUILD_TESTS=OFF -DFORESTPILOT_BUILD_BENCH=OFF
rm -rf dist
cpack --config build-package/CPackConfig.cmake -B dist >/dev/null
rm -rf dist/_CPack_Packages
ls -1 dist/*.deb

main_job() {  # the commands a user runs once the packages are installed (in $1: "" or a chroot)
  local run=(bash -euo pipefail -c)
  [ -n "$1" ] && run=(chroot "$1" /usr/bin/env -i PATH=/usr/bin:/bin HOME=/root bash -euo pipefail -c)
  "${run[@]}" 'command -v forestpilot && forestpilot --version'
  "${run[@]}" 'cd /tmp && forestpilot reproduce --quick --out runs/package-check && ls runs/package-check/report.md'
  "${run[@]}" 'python3 -c "import forestpilot, numpy; print(\"python:\", forestpilot.__file__, forestpilot.__version__)"'
}

if [ "$mode" = --install ]; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo=sudo
  $sudo apt-get install -y ./dist/*.deb
  main_job ""
elif [ "$mode" = --clean-room ]; then
  [ "$(id -u)" -eq 0 ] || { echo "error: --clean-room needs root (debootstrap, chroot)" >&2; exit 1; }
  if ! command -v debootstrap >/dev/null; then
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends debootstrap >/dev/null
  fi
  root=$(mktemp -d /tmp/forestpilot-clean-room.XXXXXX)
  log=$root.log
  clean_up() {  # unmount, and only then remove the chroot (never the host's /proc or /dev)
    local m
    for m in "$root/proc" "$root/dev"; do
      if mountpoint -q "$m" && ! umount "$m" && ! umount -l "$m"; then
        echo "error: cannot unmount $m; remove $root by hand once it is unmounted" >&2
        return
      fi
    done
    rm -rf "$root" "$log"
  }
  trap clean_up EXIT
  fail_with_log() { echo "error: $1; the end of $log:" >&2; tail -n 20 "$log" >&2; exit 1; }
  echo "forestpilot: a minimal Debian 12 in $root (debootstrap)" >&2
  debootstrap --variant=minbase bookworm "$root" http://deb.debian.org/debian >"$log" 2>&1 ||
    fail_with_log "debootstrap failed"
  mount --bind /proc "$root/proc"
  mount --bind /dev "$root/dev"
  cp dist/*.deb "$root/tmp/"
  chroot "$root" apt-get update -qq >>"$log" 2>&1 || fail_with_log "apt-get update failed"
  chroot "$root" env DEBIAN_FRONTEND=noninteractive sh -c 'apt-get install -y -qq /tmp/*.deb' \
    >>"$log" 2>&1 || fail_with_log "installing the packages failed"
  echo "apt set up $(grep -c '^Setting up' "$log") packages"
  echo "installed: $(chroot "$root" dpkg-query -W -f '${Package} ' forestpilot libforestpilot-dev python3-forestpilot)"
  main_job "$root"
  # a program of one's own, against the installed package (a compiler is the user's to install)
  chroot "$root" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq g++ ninja-build \
    >>"$log" 2>&1 || fail_with_log "installing g++ failed"
  cp -r examples "$root/tmp/"
  chroot "$root" bash -euo pipefail -c 'cd /tmp && cmake -S examples/replay_policy -B build-example -G Ninja >/dev/null &&
    cmake --build build-example >/dev/null && echo "example: built /tmp/build-example/replay_policy"'
fi
