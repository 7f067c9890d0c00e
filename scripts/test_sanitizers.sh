#!/usr/bin/env bash
# The test suite under sanitizers, each in its own build folder so the
# normal build is untouched (scripts/sanitizer_builds.sh says how they are
# built: clang -O1, no Python module, no benchmarks):
#   1. AddressSanitizer + UndefinedBehaviorSanitizer (TOONKIT_SANITIZE): every
#      ctest of the build, i.e. the C++ tests, the stress suite, the
#      malformed-input corpus, the atomic-write kills, the fuzz regression
#      replays, the out-of-tree plugin and the render cases (the toonkit
#      command is instrumented). The Python tests are not run: the module is
#      not built (see sanitizer_builds.sh);
#   2. ThreadSanitizer (TOONKIT_TSAN) on the threaded parts: the rasterizer,
#      the pipeline and the stress invariants (thread counts).
#   scripts/test_sanitizers.sh [asan|tsan|all]   (default all)
# Build folders: build-stress-asan, build-stress-tsan (TOONKIT_SANITIZER_BUILD_PREFIX
# overrides "build-stress"). Prints the time each part took.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
source "$here/scripts/sanitizer_builds.sh"
what=${1:-all}
jobs=$(nproc)

# took WHAT START_SECONDS START_CPU: prints the wall and CPU time since then.
took() {
  cpu_used
  echo "test_sanitizers: $1 took $((SECONDS - $2)) s ($((cpu - $3)) CPU s)"
}

run_asan() {
  local b start=$SECONDS start_cpu
  cpu_used; start_cpu=$cpu
  b=$(configure_asan "$here")
  cmake --build "$b" -j "$jobs"
  took "ASan+UBSan build" $start $start_cpu
  local tests=$SECONDS tests_cpu=$cpu
  ctest --test-dir "$b" --output-on-failure -j "$jobs" --timeout 1800
  took "ASan+UBSan tests" $tests $tests_cpu
}

run_tsan() {
  local b start=$SECONDS start_cpu
  cpu_used; start_cpu=$cpu
  b=$(configure_tsan "$here")
  # (A test binary depends on every plugin target, so they are built too.)
  cmake --build "$b" -j "$jobs" --target test_raster test_pipeline test_stress_invariants
  took "TSan build" $start $start_cpu
  local tests=$SECONDS tests_cpu=$cpu
  # TBB itself (Debian's libtbb12) is not instrumented: its own
  # synchronisation is invisible to TSan. tsan.supp silences what TBB's
  # library calls itself (called_from_lib), never toonkit code; but the
  # fork and join of a parallel_for happen inside libtbb too, so TSan still
  # reports data handed from one loop to the next (and TBB's own task object)
  # as races until TBB is built with -fsanitize=thread.
  TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$here/tests/stress/tsan.supp" \
    ctest --test-dir "$b" --output-on-failure -j "$jobs" --timeout 1800 \
          -R '^(Raster|Projection|Resolve|GBufferChannels|Pipeline|StressInvariants)\.'
  took "TSan tests" $tests $tests_cpu
}

case "$what" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
  *) echo "test_sanitizers.sh: unknown part '$what' (asan, tsan or all)" >&2; exit 2 ;;
esac
