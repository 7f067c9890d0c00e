#!/usr/bin/env bash
# Fuzzes each libFuzzer target (tests/stress/fuzz) for N seconds, one target
# per core at a time (TOONKIT_FUZZ_JOBS to change that):
#   scripts/fuzz.sh [SECONDS] [TARGET...]     default 120 s, every target
# Targets: fuzz_style fuzz_params fuzz_gltf fuzz_ply fuzz_obj. They are built
# in the ASan+UBSan build (build-stress-asan, shared with
# scripts/test_sanitizers.sh asan; see scripts/sanitizer_builds.sh); needs
# clang-14 and libclang-rt-14-dev (scripts/setup.sh --fuzz). Each run starts
# from the seeds (tests/data, tests/stress/fuzz/seeds) and from every input a
# fuzzer crashed on before (tests/stress/fuzz/regressions/<target>/), so those
# are replayed first; the growing corpus stays in the build folder. A crashing
# input is copied to tests/stress/fuzz/regressions/<target>/, where ctest
# replays it in every build (commit it with the fix). Exits non-zero when any
# target crashed.
# Seeded runs (CI): TOONKIT_FUZZ_SEED=N fixes libFuzzer's seed and
# TOONKIT_FUZZ_RUNS="fuzz_style=600000 fuzz_gltf=..." caps each target's runs
# (a slower machine that hits SECONDS first runs fewer), so every run starts
# the same way and explores nearly the same inputs; not exactly the same:
# libFuzzer's corpus still varies by a few percent from run to run here (see
# .ci/run). Without them each run explores afresh.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
source "$here/scripts/sanitizer_builds.sh"
seconds=${1:-120}
shift || true
targets=("$@")
# The slowest first (at the run counts CI gives them), so that side by side
# they finish close together.
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_obj fuzz_ply fuzz_style fuzz_params fuzz_gltf)
b=$(configure_asan "$here")
cmake --build "$b" -j "$(nproc)" --target "${targets[@]}"
work="$b/tests/stress/fuzz_work"
data="$here/tests/data"
seeds_of() {
  case "$1" in
    fuzz_style) echo "$here/tests/stress/fuzz/seeds/style" ;;
    fuzz_params) echo "$here/tests/stress/fuzz/seeds/params" ;;
    fuzz_gltf) echo "$data/scene.gltf $data/blender/blender_scene.gltf $data/animated.gltf" ;;
    fuzz_ply) echo "$data/tetra_le.ply $data/tetra_be.ply $data/quad_ascii.ply" ;;
    fuzz_obj) echo "$data/cube.obj" ;;
  esac
  local regressions="$here/tests/stress/fuzz/regressions/$1"
  [ -d "$regressions" ] && echo "$regressions"
  return 0
}
# One target's run; its report line goes to $b/fuzz_$t.result, its status is
# the exit code.
fuzz_one() {
  local t=$1 corpus="$b/fuzz_corpus/$1" crashes="$b/fuzz_crashes/$1" start=$SECONDS
  mkdir -p "$corpus" "$crashes"
  for s in $(seeds_of "$t"); do
    if [ -d "$s" ]; then cp -n "$s"/* "$corpus"/; else cp -n "$s" "$corpus"/; fi
  done
  local extra=()
  [ -n "${TOONKIT_FUZZ_SEED:-}" ] && extra+=(-seed="$TOONKIT_FUZZ_SEED")
  for spec in ${TOONKIT_FUZZ_RUNS:-}; do
    [ "${spec%%=*}" = "$t" ] && extra+=(-runs="${spec#*=}")
  done
  # -rss_limit_mb: a loader asked for a huge count must refuse it, not try.
  # A leak on the way out of a refused input is a crash too (detect_leaks).
  if TOONKIT_PLUGIN_PATH= TOONKIT_FUZZ_WORK="$work" ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
     "$b/bin/$t" "$corpus" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
                 -artifact_prefix="$crashes/" -print_final_stats=1 ${extra[@]+"${extra[@]}"} \
                 >"$b/fuzz_$t.log" 2>&1; then
    echo "fuzz.sh: $t: $((SECONDS - start)) s, $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$b/fuzz_$t.log" | grep -o '[0-9]*$') runs, $(ls "$corpus" | wc -l) corpus inputs, no crash" >"$b/fuzz_$t.result"
    return 0
  fi
  {
    echo "fuzz.sh: $t: crashed after $((SECONDS - start)) s; see $b/fuzz_$t.log"
    tail -40 "$b/fuzz_$t.log"
  } >"$b/fuzz_$t.result"
  mkdir -p "$here/tests/stress/fuzz/regressions/$t"
  cp "$crashes"/* "$here/tests/stress/fuzz/regressions/$t"/ 2>/dev/null || true
  return 1
}

# libFuzzer runs one process on one core, so the targets run side by side,
# TOONKIT_FUZZ_JOBS at a time (default: one per core). Each target has its
# own corpus, seed and run count, and names its input files by process id,
# so none reads or writes another's files.
jobs=${TOONKIT_FUZZ_JOBS:-$(nproc)}
mkdir -p "$work"
for t in "${targets[@]}"; do
  rm -f "$b/fuzz_$t.result" "$b/fuzz_$t.status"
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
  ( if fuzz_one "$t"; then echo 0; else echo 1; fi >"$b/fuzz_$t.status" ) &
done
wait
# Reports in target order, once all have finished.
failed=0
for t in "${targets[@]}"; do
  cat "$b/fuzz_$t.result" 2>/dev/null || echo "fuzz.sh: $t: no report (see $b/fuzz_$t.log)"
  [ "$(cat "$b/fuzz_$t.status" 2>/dev/null)" = 0 ] || failed=1
done
exit $failed
