# Benchmarks (built when TOONKIT_BENCH is on). They print figures and never
# fail on them; bench/run drives them (bench/README.md).
find_package(TBB CONFIG REQUIRED)

# toonkit_add_bench(NAME SOURCE): one benchmark executable, bench_NAME.
function(toonkit_add_bench name source)
  add_executable(bench_${name} ${source})
  target_link_libraries(bench_${name} PRIVATE toonkit TBB::tbb nlohmann_json::nlohmann_json)
endfunction()

toonkit_add_bench(gbuffer gbuffer_bench.cpp)
toonkit_add_bench(pipeline pipeline_bench.cpp)
toonkit_add_bench(kernels kernels_bench.cpp)
