#!/usr/bin/env bash
# The whole test suite on a fresh Debian 12 machine: installs what is missing
# (including Blender, POV-Ray and Xvfb for the reference checks), builds, runs
# every C++ and Python test through ctest, then regenerates two scenes'
# reference renders and checks them against the committed ones.
#   scripts/test.sh [--quick]   --quick: skip the reference reproducibility check
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
quick=0
for arg in "$@"; do
  case "$arg" in
    --quick) quick=1 ;;
    *) echo "test.sh: unknown option '$arg'" >&2; exit 2 ;;
  esac
done

"$here/scripts/setup.sh" --references
ctest --test-dir "$here/build" --output-on-failure -j "$(nproc)" --timeout 900
if [ $quick = 0 ] && [ -x "$here/reference/check_reproducible.sh" ]; then
  "$here/reference/check_reproducible.sh" teapot sphere_plane
fi
