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
#   2. ThreadSanitizer (TOONKIT_TSAN) on the threaded parts ($tsan_tests
#      below): the rasterizer, the pipeline and its parallel edge-stage runs,
#      the compositor's bands, the object lines, and the same-bytes-at-any-
#      thread-count tests. Against a oneTBB built with -fsanitize=thread
#      (Debian's own 2021.8.0 source and patches, built once by
#      scripts/build_onetbb_tsan.sh into build-deps/, about a minute), so
#      TSan sees TBB's fork/join and what it reports is a race in toonkit.
#      Not the image I/O or the toon shader's shadows: OpenImageIO's thread
#      pool and Embree are not instrumented, so TSan cannot see their own
#      synchronisation (tests/stress/tsan.supp says more);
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
  # Embree preloaded: loaded by dlopen (toonkit_raytrace.so, on first use) its
  # thread-local storage is dynamic, and LeakSanitizer (clang 14) reads that
  # block of a thread as garbage and its tracer crashes at exit ("Tracer caught
  # signal 11", after "DTLS ... at 0x0005...") in every process that ran
  # Embree; loaded at start-up its storage is static. Nothing else changes.
  local embree
  # (awk reads to the end: an early exit would kill ldconfig with SIGPIPE,
  # which pipefail makes this script's failure.)
  embree=$("$(command -v ldconfig || echo /sbin/ldconfig)" -p | awk '/libembree3\.so\.3 / && !p {p = $NF} END {print p}')
  LD_PRELOAD=$embree ctest --test-dir "$b" --output-on-failure -j "$jobs" --timeout 1800
  took "ASan+UBSan tests" $tests $tests_cpu
}

# The threaded parts under TSan: the rasterizer (Raster, Projection, Resolve,
# GBufferChannels), the pipeline with its parallel edge-stage runs
# (Pipeline), the compositor's bands (Compositor), the object lines and their
# shared topology cache (ObjectLines, ObjectLinesReference), the motion
# channels written by the tile pass and a shot's reuse of topology and poses
# (Motion, ShotReuse), the
# same-bytes-at-any-thread-count invariants (StressInvariants), and the region
# every large buffer comes from, used by threads at once (LargeBuffers).
tsan_targets=(test_raster test_camera test_resolve test_pipeline test_stress_invariants test_compositor test_object_lines
              test_object_lines_reference test_large_buffers test_motion test_shot_reuse test_centre_lines)
tsan_tests='^(Raster|Projection|Resolve|GBufferChannels|Pipeline|StressInvariants|Compositor|ObjectLines|ObjectLinesReference|LargeBuffers|Motion|ShotReuse|CentreLines)\.'
# Left out, as the toon shader's shadows are (tests/stress/tsan.supp): the
# object lines' hidden-line tests, whose rays go through Embree (built
# against Debian's uninstrumented TBB, its task_group_context handed between
# threads where TSan cannot see it).
tsan_excluded='^ObjectLines\.test1[4-9]_'

run_tsan() {
  local b start=$SECONDS start_cpu tbb t
  cpu_used; start_cpu=$cpu
  tbb=$("$here/scripts/build_onetbb_tsan.sh")
  took "TSan oneTBB (built once into $tbb)" $start $start_cpu
  local build=$SECONDS build_cpu=$cpu
  b=$(configure_tsan "$here")
  # (A test binary depends on every plugin target, so they are built too.)
  cmake --build "$b" -j "$jobs" --target "${tsan_targets[@]}"
  # The instrumented libtbb.so.12 is the one each test loads, by its RUNPATH,
  # not Debian's: that is what lets TSan see a parallel_for's fork and join.
  # (One libtbb.so.12 per process: OpenImageIO and Embree, built against
  # Debian's, bind to the same one when they are loaded.)
  for t in "${tsan_targets[@]}"; do
    # (grep without -q: under pipefail, ldd killed by SIGPIPE would fail the test.)
    if ! ldd "$b/bin/$t" | grep -F "libtbb.so.12 => $tbb/lib/libtbb.so.12 " >/dev/null; then
      echo "test_sanitizers: $t does not load the TSan oneTBB from $tbb/lib:" >&2
      ldd "$b/bin/$t" | grep tbb >&2
      exit 1
    fi
  done
  took "TSan build" $build $build_cpu
  local tests=$SECONDS tests_cpu=$cpu
  # tsan.supp says why each entry is there (none for TBB: it is instrumented).
  TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$here/tests/stress/tsan.supp" \
    ctest --test-dir "$b" --output-on-failure -j "$jobs" --timeout 1800 -R "$tsan_tests" -E "$tsan_excluded"
  took "TSan tests" $tests $tests_cpu
}

case "$what" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
  *) echo "test_sanitizers.sh: unknown part '$what' (asan, tsan or all)" >&2; exit 2 ;;
esac
