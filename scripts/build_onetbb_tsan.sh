#!/usr/bin/env bash
# Builds Debian's oneTBB (bookworm's onetbb 2021.8.0-2+deb12u1: the upstream
# source with Debian's patches, i.e. the libtbb12 the rest of the system
# uses) with clang and -fsanitize=thread, once, into a cache folder, and
# prints that folder (the install prefix) on stdout. Quick when it is already
# built: a stamp in the prefix records how it was built.
#   scripts/build_onetbb_tsan.sh
# Why: ThreadSanitizer sees only the synchronisation of instrumented code.
# Debian's libtbb12 is not instrumented, so the fork and join of every
# parallel_for (and TBB's hand-over of task objects between its threads) is
# invisible, and TSan reports each hand-over as a race. Built with TSan, TBB's
# own atomics and waits are seen, and what TSan still reports is real.
#
# Only libtbb is built: not tbbmalloc (toonkit does not use it; without it in
# the prefix TBB's cache_aligned_allocator falls back to malloc, which TSan
# intercepts and tracks) and not tbbbind (hwloc). Same version and soname
# (libtbb.so.12) as Debian's, so the libraries in the process built against
# Debian's TBB (OpenImageIO, Embree) bind to this one at run time: the
# dynamic loader loads one libtbb.so.12 per process, and the TSan build's
# executables find this one first through their RUNPATH.
#
# Cache: build-deps/ in the repository (ignored by git), or
# $TOONKIT_DEPS_DIR: build-deps/downloads/ (the two tarballs, checked against
# their sha256), build-deps/onetbb-2021.8.0-tsan/ (the prefix). The source and
# build trees are removed after the install. Needs curl, xz-utils, patch,
# cmake, ninja and clang (scripts/setup.sh --fuzz installs them).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
deps=${TOONKIT_DEPS_DIR:-$here/build-deps}
version=2021.8.0
debian_revision=2+deb12u1
pool=http://deb.debian.org/debian/pool/main/o/onetbb
orig=onetbb_$version.orig.tar.xz
orig_sha256=7e9111b8bb59c8800bf6d0b06afe7b0891937443d2dae1ee1101c8e2ede6a7ef
debian=onetbb_$version-$debian_revision.debian.tar.xz
debian_sha256=b83a270205b38cdf66972fa1467c3e29493b88b92ecacf4f3672e87d67199df5
prefix=$deps/onetbb-$version-tsan
cc=${TOONKIT_TSAN_CC:-clang}
cxx=${TOONKIT_TSAN_CXX:-clang++}

log() { echo "build_onetbb_tsan: $*" >&2; }

# What the build depends on; a different recipe rebuilds.
recipe="onetbb $version-$debian_revision $orig_sha256 $debian_sha256 TBB_SANITIZE=thread TBBMALLOC_BUILD=OFF RelWithDebInfo recipe-1 $("$cxx" --version | sed -n 1p)"
if [ -f "$prefix/.toonkit-recipe" ] && [ "$(cat "$prefix/.toonkit-recipe")" = "$recipe" ] &&
   [ -f "$prefix/lib/cmake/TBB/TBBConfig.cmake" ]; then
  echo "$prefix"
  exit 0
fi

start=$SECONDS
mkdir -p "$deps/downloads"
# fetch FILE SHA256: downloads FILE from Debian's pool unless it is there with
# the right checksum; refuses a file with the wrong one.
fetch() {
  local f="$deps/downloads/$1"
  if ! { [ -f "$f" ] && echo "$2  $f" | sha256sum -c --quiet - >/dev/null 2>&1; }; then
    log "downloading $pool/$1"
    curl -fsSL --retry 3 -o "$f.part" "$pool/$1"
    if ! echo "$2  $f.part" | sha256sum -c --quiet -; then
      log "$1: wrong sha256 (expected $2), refusing it"
      rm -f "$f.part"
      exit 1
    fi
    mv "$f.part" "$f"
  fi
}
fetch "$orig" "$orig_sha256"
fetch "$debian" "$debian_sha256"

work=$deps/onetbb-$version-tsan.work
rm -rf "$work" "$prefix"
mkdir -p "$work"
tar -xf "$deps/downloads/$orig" -C "$work"
src=$work/oneTBB-$version
tar -xf "$deps/downloads/$debian" -C "$src"
# Debian's patches, in Debian's order (debian/patches/series, -p1 each).
while read -r p _; do
  case "$p" in ''|'#'*) continue ;; esac
  patch -d "$src" -p1 --quiet --forward <"$src/debian/patches/$p"
done <"$src/debian/patches/series"
log "applied $(grep -cv '^\s*\(#\|$\)' "$src/debian/patches/series") Debian patches"

# TBB_SANITIZE=thread (oneTBB's cmake/sanitize.cmake) adds -fsanitize=thread
# to the compile and link flags and turns IPO off; TBB defines
# __TBB_USE_SANITIZERS from the compiler and then, among others, stops using
# RTLD_DEEPBIND. TBB_STRICT=OFF: clang 14 warns where GCC did not, and the
# warnings are not ours to fix. RelWithDebInfo: -O2 -g, release library names
# (libtbb.so.12, not libtbb_debug) and stacks with lines in TSan's reports.
cmake -S "$src" -B "$work/build" -G Ninja \
  -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_INSTALL_PREFIX="$prefix" -DCMAKE_INSTALL_LIBDIR=lib \
  -DTBB_SANITIZE=thread -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF -DTBB_STRICT=OFF \
  -DTBBMALLOC_BUILD=OFF -DTBB4PY_BUILD=OFF -DTBB_DISABLE_HWLOC_AUTOMATIC_SEARCH=ON >&2
cmake --build "$work/build" -j "${TOONKIT_JOBS:-$(nproc)}" >&2
cmake --install "$work/build" >&2
rm -rf "$work"
echo "$recipe" >"$prefix/.toonkit-recipe"
log "built and installed into $prefix in $((SECONDS - start)) s"
echo "$prefix"
