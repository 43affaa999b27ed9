#!/usr/bin/env bash
# The installed package, not the build tree: installs the build into a fresh prefix, then
#   - the installed command line reports the project's version and flies from the prefix,
#   - the example (examples/replay_policy) configures with find_package(forestpilot) against the
#     prefix only, builds, and replays a policy's recorded flight from its camera frames with the
#     commands the command line computed when it flew it.
# Usage: installed_library_test.sh BUILD_DIR SOURCE_DIR WORK_DIR VERSION
set -euo pipefail
build=$1 source=$2 work=$3 version=$4
rm -rf "$work"
mkdir -p "$work"
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >"$work/install.log"
fp=$prefix/bin/forestpilot
fail() { echo "FAILED: $*" >&2; exit 1; }

[ "$("$fp" --version)" = "forestpilot $version" ] || fail "--version says '$("$fp" --version)'"
for f in include/forestpilot/control/controller.hpp include/forestpilot/core/version.hpp \
         lib/cmake/forestpilot/forestpilotConfig.cmake lib/libforestpilot_vision.a \
         share/bash-completion/completions/forestpilot share/forestpilot/worlds/slalom.yaml; do
  [ -e "$prefix/$f" ] || fail "$f is not installed"
done
echo "ok: installed in $prefix, --version says forestpilot $version"

# a policy trained on the expert's flight, then its own flight with the camera frames kept
"$fp" fly --world park --pilot expert --distance 30 --out "$work/expert.db" >/dev/null
# (a fixed ridge strength: the search over it is the command line tests')
"$fp" train --data "$work/expert.db" --out "$work/policy.json" --lambda 10 --quiet >/dev/null
"$fp" fly --world park --seed 7 --policy "$work/policy.json" --no-label --distance 15 \
  --frames png --out "$work/policy.db" >/dev/null
echo "ok: the installed command line trained a policy and flew it"

# the example, against the prefix only (no build tree on any path)
cmake -S "$source/examples/replay_policy" -B "$work/example" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" >"$work/example-configure.log" ||
  { cat "$work/example-configure.log" >&2; fail "the example does not configure"; }
found=$(sed -n 's/^forestpilot_DIR:PATH=//p' "$work/example/CMakeCache.txt")
[ "$found" = "$prefix/lib/cmake/forestpilot" ] || fail "the example found forestpilot in '$found'"
cmake --build "$work/example" >"$work/example-build.log" 2>&1 ||
  { cat "$work/example-build.log" >&2; fail "the example does not build"; }
warnings=$(grep -c "warning:" "$work/example-build.log" || true)
[ "$warnings" = 0 ] || { cat "$work/example-build.log" >&2; fail "the example builds with $warnings warnings"; }
echo "ok: examples/replay_policy builds against the installed package, without warnings"

"$work/example/replay_policy" "$work/policy.json" "$work/policy.db" >"$work/replay.txt" ||
  fail "the example failed: $(cat "$work/replay.txt")"
summary=$(tail -n 1 "$work/replay.txt")
steps=$(grep -vc '^#' "$work/replay.txt" || true)
frames=$(sqlite3 "$work/policy.db" "select count(*) from frames")
[ "$steps" = "$frames" ] || fail "the example replayed $steps of the recording's $frames frames"
awk '!/^#/ { d = $2 - $3; if (d < 0) d = -d; if (d > 1e-6) bad++ } END { exit bad > 0 }' \
  "$work/replay.txt" || fail "the example's commands differ from the recorded ones: $summary"
[[ "$summary" == *"largest difference from the recording 0" ]] ||
  fail "the example's commands are not exactly the recorded ones: $summary"
echo "ok: the example's commands on the $frames frames are the recorded ones ($summary)"
