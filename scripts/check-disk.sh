#!/usr/bin/env bash
# Stops with a clear error, before a build or a test run starts, when a folder's file system has
# less room than the run needs: a disk that fills up halfway fails some other step later, with
# "database or disk is full" in a test that has nothing to do with it.
# Usage: scripts/check-disk.sh DIR MEGABYTES WHAT
#   e.g. scripts/check-disk.sh build 1500 "the Release build"
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: scripts/check-disk.sh DIR MEGABYTES WHAT" >&2; exit 2; }
dir=$1 need=$2 what=$3
mkdir -p "$dir"
free=$(df -Pm "$dir" | awk 'NR == 2 { print $4 }')
if [ "$free" -lt "$need" ]; then
  echo "error: $dir has $free MB free, and $what needs about $need MB; free some room" \
    "(old build folders; ccache's cache: ccache -C) or run on a larger disk" >&2
  exit 1
fi
