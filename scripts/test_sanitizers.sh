#!/usr/bin/env bash
# The test suite under sanitizers, each in its own build folder so the
# normal build is untouched:
#   1. AddressSanitizer + UndefinedBehaviorSanitizer (TOONKIT_SANITIZE): every
#      C++ test, the stress suite, the malformed-input corpus and the render
#      cases (the toonkit command is instrumented; the Python module is not
#      built: an instrumented extension needs the ASan runtime preloaded into
#      the interpreter);
#   2. ThreadSanitizer (TOONKIT_TSAN) on the threaded parts: the rasterizer,
#      the pipeline and the stress invariants (thread counts).
#   scripts/test_sanitizers.sh [asan|tsan|all]   (default all)
# Build folders: build-stress-asan, build-stress-tsan (TOONKIT_SANITIZER_BUILD_PREFIX
# overrides "build-stress"). Prints the time each part took.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
what=${1:-all}
prefix=${TOONKIT_SANITIZER_BUILD_PREFIX:-build-stress}
jobs=$(nproc)
common=(-G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTOONKIT_PYTHON=OFF -DTOONKIT_BENCH=OFF)

run_asan() {
  local b="$here/$prefix-asan" start=$SECONDS
  cmake -S "$here" -B "$b" "${common[@]}" -DTOONKIT_SANITIZE=ON >/dev/null
  cmake --build "$b" -j "$jobs"
  # detect_leaks: libraries loaded with dlopen keep their allocations until
  # exit by design; a leak report would still fail the run, so leaks stay on.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir "$b" --output-on-failure -j "$jobs" --timeout 1800
  echo "test_sanitizers: ASan+UBSan took $((SECONDS - start)) s"
}

run_tsan() {
  local b="$here/$prefix-tsan" start=$SECONDS
  cmake -S "$here" -B "$b" "${common[@]}" -DTOONKIT_TSAN=ON >/dev/null
  local plugins=()
  for p in toon flat phong depth_map normal_map sobel contour id_boundary silhouette crease border; do
    plugins+=("toonkit_plugin_$p")
  done
  cmake --build "$b" -j "$jobs" --target test_raster test_pipeline test_stress_invariants "${plugins[@]}"
  # TBB itself is not instrumented: its own synchronisation is invisible to
  # TSan, which then reports the hand-over of work between TBB threads.
  # tsan.supp names only TBB's internals, never toonkit code.
  TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$here/tests/stress/tsan.supp" \
    ctest --test-dir "$b" --output-on-failure -j "$jobs" --timeout 1800 \
          -R '^(Raster|Projection|Resolve|GBufferChannels|Pipeline|StressInvariants)\.'
  echo "test_sanitizers: TSan took $((SECONDS - start)) s"
}

case "$what" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
  *) echo "test_sanitizers.sh: unknown part '$what' (asan, tsan or all)" >&2; exit 2 ;;
esac
