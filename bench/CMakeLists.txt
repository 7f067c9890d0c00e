# Benchmarks (built when TOONKIT_BENCH is on). They print figures and never
# fail on them; bench/run drives them (bench/README.md).
find_package(TBB CONFIG REQUIRED)

# toonkit_add_bench(NAME SOURCE): one benchmark executable, bench_NAME.
function(toonkit_add_bench name source)
  add_executable(bench_${name} ${source})
  target_link_libraries(bench_${name} PRIVATE toonkit TBB::tbb nlohmann_json::nlohmann_json)
  add_dependencies(bench_${name} toonkit_raytrace)  # loaded at run time (toonkit/raytrace.h)
endfunction()

toonkit_add_bench(gbuffer gbuffer_bench.cpp)
toonkit_add_bench(pipeline pipeline_bench.cpp)
toonkit_add_bench(kernels kernels_bench.cpp)
# Compiles the sobel plugin's class in (TOONKIT_PLUGIN_STATIC) and loads the
# built plugin too, to time the boundary between them.
toonkit_add_bench(plugin_boundary plugin_boundary_bench.cpp)
add_dependencies(bench_plugin_boundary toonkit_plugin_sobel)

# The edge kernels on one float plane, for bench/sobel_vs_opencv.py (which
# times OpenCV's cv2.Sobel on the same buffer in the same run).
toonkit_add_bench(filter_timing filter_timing.cpp)
toonkit_add_bench(error_frames error_frames.cpp)
# composite() alone on a frame's lines, plain and as styled strokes (issue 26).
toonkit_add_bench(strokes strokes_bench.cpp)

# Each shader plugin's class compiled in, on a real 1920x1080 G-buffer
# (toon's shadows load the ray-query module, toonkit/raytrace.h).
toonkit_add_bench(shaders shaders_bench.cpp)
target_include_directories(bench_shaders PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(bench_shaders PRIVATE TOONKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Issue 26's object-space geometry: intersections against a plane, hidden lines, QI agreement.
toonkit_add_bench(object_lines object_lines_bench.cpp)
