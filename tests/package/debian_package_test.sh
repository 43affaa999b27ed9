#!/usr/bin/env bash
# The Debian packages CPack builds from the build tree (cmake/ForestpilotPackage.cmake):
#   forestpilot: the command line (its library dependencies declared by dpkg-shlibdeps), the bash
#     completion, the worlds and the docs, under /usr; unpacked, its binary runs;
#   libforestpilot-dev: the static libraries, headers and the CMake package; it depends on
#     forestpilot of the same version and on the -dev packages that find_package(forestpilot) needs;
#   python3-forestpilot (unless the build has no Python module): the Python module in Debian's
#     dist-packages; unpacked, it imports.
# Installing them with apt is scripts/package.sh --install (it changes the machine: not a test).
# Usage: debian_package_test.sh BUILD_DIR WORK_DIR VERSION python|no-python
set -euo pipefail
build=$1 work=$2 version=$3 with_python=$4
rm -rf "$work"
mkdir -p "$work"
fail() { echo "FAILED: $*" >&2; exit 1; }

cpack --config "$build/CPackConfig.cmake" -B "$work" >"$work/cpack.log" 2>&1 ||
  { cat "$work/cpack.log" >&2; fail "cpack failed"; }
arch=$(dpkg --print-architecture)
runtime=$work/forestpilot_${version}_${arch}.deb
dev=$work/libforestpilot-dev_${version}_${arch}.deb
python=$work/python3-forestpilot_${version}_${arch}.deb
[ -f "$runtime" ] && [ -f "$dev" ] || { ls "$work" >&2; fail "the packages are not there"; }
if [ "$with_python" = python ]; then
  [ -f "$python" ] || { ls "$work" >&2; fail "python3-forestpilot is not there"; }
elif [ -e "$python" ]; then
  fail "python3-forestpilot was built without the Python module"
fi
echo "ok: built $(cd "$work" && ls -- *.deb | tr '\n' ' ')"

depends=$(dpkg-deb -f "$runtime" Depends)
for lib in libopencv-core libopencv-imgcodecs libyaml-cpp libsqlite3 libopenblas libavcodec libc6; do
  [[ "$depends" == *"$lib"* ]] || fail "forestpilot does not depend on $lib: $depends"
done
echo "ok: forestpilot depends on $depends"
dev_depends=$(dpkg-deb -f "$dev" Depends)
for pkg in "forestpilot (= $version)" libopencv-dev libeigen3-dev libcpp-httplib-dev pkg-config; do
  [[ "$dev_depends" == *"$pkg"* ]] || fail "libforestpilot-dev does not depend on $pkg"
done
echo "ok: libforestpilot-dev depends on forestpilot (= $version) and the -dev packages"

dpkg-deb -c "$runtime" >"$work/runtime.txt"
dpkg-deb -c "$dev" >"$work/dev.txt"
for f in ./usr/bin/forestpilot ./usr/share/bash-completion/completions/forestpilot \
         ./usr/share/forestpilot/worlds/slalom.yaml ./usr/share/doc/forestpilot/README.md; do
  grep -q " $f\$" "$work/runtime.txt" || fail "forestpilot lacks $f"
done
for f in ./usr/include/forestpilot/control/controller.hpp ./usr/lib/libforestpilot_core.a \
         ./usr/lib/cmake/forestpilot/forestpilotConfig.cmake \
         ./usr/lib/cmake/forestpilot/forestpilotTargets.cmake; do
  grep -q " $f\$" "$work/dev.txt" || fail "libforestpilot-dev lacks $f"
done
if grep -q "include/forestpilot" "$work/runtime.txt" || grep -q "bin/forestpilot" "$work/dev.txt"; then
  fail "the two packages overlap"
fi
echo "ok: each package holds its own files"

dpkg-deb -x "$runtime" "$work/root"
[ "$("$work/root/usr/bin/forestpilot" --version)" = "forestpilot $version" ] ||
  fail "the packaged binary does not run"
echo "ok: the packaged binary runs: $("$work/root/usr/bin/forestpilot" --version)"
[ "$with_python" = python ] || exit 0

python_depends=$(dpkg-deb -f "$python" Depends)
for pkg in python3-numpy "python3 (>=" libopencv-core; do
  [[ "$python_depends" == *"$pkg"* ]] || fail "python3-forestpilot does not depend on $pkg: $python_depends"
done
dpkg-deb -c "$python" >"$work/python.txt"
grep -q " ./usr/lib/python3/dist-packages/forestpilot/__init__.py$" "$work/python.txt" &&
  grep -q " ./usr/lib/python3/dist-packages/forestpilot/_forestpilot.*\.so$" "$work/python.txt" ||
  fail "python3-forestpilot lacks the module"
echo "ok: python3-forestpilot depends on $python_depends"

dpkg-deb -x "$python" "$work/root"
imported=$(cd "$work" && PYTHONPATH="$work/root/usr/lib/python3/dist-packages" /usr/bin/python3 -c \
  "import forestpilot; print(forestpilot.__file__, forestpilot.__version__)")
[[ "$imported" == "$work/root/usr/lib/python3/dist-packages/forestpilot/__init__.py $version" ]] ||
  fail "the packaged module does not import: $imported"
echo "ok: the packaged module imports: $imported"
