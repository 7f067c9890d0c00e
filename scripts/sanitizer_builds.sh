# Sourced by test_sanitizers.sh and fuzz.sh: how the sanitizer build folders
# are configured, in one place, so both scripts share build-stress-asan
# without reconfiguring (and rebuilding) it.
#
# Both builds are clang -O1 -gline-tables-only: a sanitizer finds the same
# bugs at -O1, and clang compiles this code base 2-7x faster than GCC at
# RelWithDebInfo (measured on core/src/raster/ and gltf_loader.cpp), which
# is what keeps the builds cheap enough for CI. NDEBUG is not defined, so
# assert() is live. No Python module (an instrumented extension needs the
# sanitizer runtime preloaded into the interpreter) and no benchmarks.
#
# The ASan build is also the fuzzing build (TOONKIT_FUZZ): everything gets
# libFuzzer's coverage instrumentation and the fuzz targets link libFuzzer,
# so the test suite and the fuzzers need one build, not two.
sanitizer_common_flags=(-G Ninja -DCMAKE_CXX_COMPILER=clang++
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only"
  -DTOONKIT_PYTHON=OFF -DTOONKIT_BENCH=OFF)

sanitizer_prefix=${TOONKIT_SANITIZER_BUILD_PREFIX:-build-stress}

# configure_asan ROOT: prints the build folder.
configure_asan() {
  local b="$1/$sanitizer_prefix-asan"
  cmake -S "$1" -B "$b" "${sanitizer_common_flags[@]}" -DTOONKIT_SANITIZE=ON -DTOONKIT_FUZZ=ON >/dev/null
  echo "$b"
}

# configure_tsan ROOT: prints the build folder. The TSan build uses a oneTBB
# built with -fsanitize=thread (scripts/build_onetbb_tsan.sh, once, into
# build-deps/), not Debian's uninstrumented libtbb12: TBB_DIR points
# find_package(TBB) at it, and CMake puts its lib/ in every binary's RUNPATH,
# so that libtbb.so.12 is the one the process loads (scripts/test_sanitizers.sh
# checks with ldd).
configure_tsan() {
  local b="$1/$sanitizer_prefix-tsan" tbb
  tbb=$("$1/scripts/build_onetbb_tsan.sh")
  cmake -S "$1" -B "$b" "${sanitizer_common_flags[@]}" -DTOONKIT_TSAN=ON \
        -DTBB_DIR="$tbb/lib/cmake/TBB" >/dev/null
  echo "$b"
}

# The runtime options every ASan+UBSan run uses (the suite and the fuzzers).
# detect_leaks: libraries loaded with dlopen keep their allocations until exit
# by design; a leak report would still fail the run, so leaks stay on.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

# Sets $cpu to the CPU seconds (user + system) this shell's finished children
# have used, so a part can print its CPU time beside its wall time: on a
# loaded machine the wall time says little. (Call it directly, not in $(...):
# a subshell has no children of its own yet.)
cpu_used() {
  local f
  f=$(mktemp)
  times >"$f"
  cpu=$(awk 'NR == 2 { n = 0; for (i = 1; i <= 2; ++i) { split($i, a, "m"); sub("s", "", a[2]); n += a[1] * 60 + a[2] }
                       printf "%d", n }' "$f")
  rm -f "$f"
}
