#!/usr/bin/env bash
# Installs toonkit into a temporary prefix, builds examples/plugin against the
# installed package (find_package(toonkit)) in a separate CMake project, and
# loads it with the installed `toonkit` command: by path and through
# TOONKIT_PLUGIN_PATH.
#   test_out_of_tree_plugin.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >/dev/null
# The plugin is built with toonkit's own compiler: the registry refuses a
# plugin whose compiler ABI differs (clang's __GXX_ABI_VERSION is not GCC's),
# as it would a user's built with another toolchain.
cxx=$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$build/CMakeCache.txt")
cmake -S "$src/examples/plugin" -B "$work/plugin" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" \
  ${cxx:+-DCMAKE_CXX_COMPILER="$cxx"} >/dev/null
cmake --build "$work/plugin" >/dev/null
lib=$work/plugin/toonkit_depth_step.so
test -f "$lib"
toonkit=$prefix/bin/toonkit

# (Output is captured before grep: `grep -q` would stop reading early and,
# under pipefail, the writer's SIGPIPE would fail the test.)
listing=$("$toonkit" plugins --plugin "$lib")
grep -q "^depth_step (edge, image)" <<<"$listing"
listing=$(TOONKIT_PLUGIN_PATH=$work/plugin "$toonkit" plugins --json)
grep -q '"name": "depth_step"' <<<"$listing"
stats=$("$toonkit" render --plugin "$lib" --style "$src/examples/plugin/style.json" --width 160 --height 120 \
  -o "$work/out.png" --stats)
grep -q "edge\[0\]:depth_step" <<<"$stats"
test -s "$work/out.png"
# The plugin drew lines: some pixels are darker than the flat fill.
/usr/bin/python3 - "$work/out.png" <<'PY'
import sys
import OpenImageIO as oiio
buf = oiio.ImageBuf(sys.argv[1])
px = buf.get_pixels(oiio.FLOAT)
dark = (px[..., :3].max(axis=2) < 0.1).sum()
assert dark > 50, f"expected the depth_step plugin to draw lines, found {dark} dark pixels"
print(f"out-of-tree plugin drew {dark} line pixels")
PY
echo "out-of-tree plugin: built against the installed package and loaded"
