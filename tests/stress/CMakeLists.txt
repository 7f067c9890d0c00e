# The stress suite (issue 9): invariants, hard geometry, hard values and the
# kernels against double precision, each tests/stress/test_stress_*.cpp its
# own GoogleTest binary (label "stress"), like tests/cpp.
file(GLOB TOONKIT_STRESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_stress_*.cpp)
foreach(source ${TOONKIT_STRESS_SOURCES})
  toonkit_add_gtest(${source} stress)
endforeach()

# The malformed-input corpus (make_malformed.py): at least 500 broken scenes
# and styles, each must give a clean one-line error from the toonkit command.
add_test(NAME stress.malformed_inputs
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_malformed.py check
                 ${CMAKE_CURRENT_BINARY_DIR}/malformed $<TARGET_FILE:toonkit_cli>)
set_tests_properties(stress.malformed_inputs PROPERTIES LABELS stress TIMEOUT 3600 ENVIRONMENT "TOONKIT_PLUGIN_PATH=")

# libFuzzer targets (fuzz/): the style parser, parameter validation, and the
# glTF, PLY and OBJ loaders. With TOONKIT_FUZZ (clang; scripts/fuzz.sh) they
# link libFuzzer; in an ordinary build the same sources are replay programs.
# Either way ctest runs each over its seeds and over every input a fuzzer ever
# crashed on (fuzz/regressions/<target>/), so a fixed crash stays fixed (a
# libFuzzer binary given files runs each once).
set(TOONKIT_FUZZ_WORK ${CMAKE_CURRENT_BINARY_DIR}/fuzz_work)
file(MAKE_DIRECTORY ${TOONKIT_FUZZ_WORK})
# A glTF seed names its buffer and texture: they sit in the work folder.
file(COPY ${PROJECT_SOURCE_DIR}/tests/data/scene.bin ${PROJECT_SOURCE_DIR}/tests/data/checker.png
     ${PROJECT_SOURCE_DIR}/tests/data/blender/blender_scene.bin
     DESTINATION ${TOONKIT_FUZZ_WORK})
function(toonkit_fuzz_target name source extension)
  add_executable(${name} fuzz/${source})
  target_link_libraries(${name} PRIVATE toonkit nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
  target_compile_definitions(${name} PRIVATE TOONKIT_FUZZ_EXTENSION="${extension}")
  get_property(plugins GLOBAL PROPERTY TOONKIT_PLUGIN_TARGETS)
  add_dependencies(${name} ${plugins})
  if(TOONKIT_FUZZ)
    target_compile_definitions(${name} PRIVATE TOONKIT_LIBFUZZER)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  endif()
  file(GLOB seeds CONFIGURE_DEPENDS ${ARGN} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions/${name}/*)
  add_test(NAME stress.fuzz_replay.${name} COMMAND ${name} ${seeds})
  set_tests_properties(stress.fuzz_replay.${name} PROPERTIES LABELS stress
    ENVIRONMENT "TOONKIT_PLUGIN_PATH=;TOONKIT_FUZZ_WORK=${TOONKIT_FUZZ_WORK}")
endfunction()
set(data ${PROJECT_SOURCE_DIR}/tests/data)
toonkit_fuzz_target(fuzz_style fuzz_style.cpp "" ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/style/*)
toonkit_fuzz_target(fuzz_params fuzz_params.cpp "" ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/params/*)
toonkit_fuzz_target(fuzz_gltf fuzz_loader.cpp ".gltf" ${data}/*.gltf ${data}/blender/*.gltf)
toonkit_fuzz_target(fuzz_ply fuzz_loader.cpp ".ply" ${data}/*.ply)
toonkit_fuzz_target(fuzz_obj fuzz_loader.cpp ".obj" ${data}/*.obj)

# Misbehaving test plugins for test_stress_plugin_boundary, each in its own folder.
set(TOONKIT_STRESS_PLUGIN_DIR ${PROJECT_BINARY_DIR}/stress_plugins)
set(kind 0)
foreach(name nan_shader inf_edge throw_edge)
  add_library(stress_plugin_${name} MODULE plugins/bad_output.cpp)
  target_link_libraries(stress_plugin_${name} PRIVATE toonkit)
  target_compile_definitions(stress_plugin_${name} PRIVATE TOONKIT_BAD_KIND=${kind})
  set_target_properties(stress_plugin_${name} PROPERTIES PREFIX "" OUTPUT_NAME toonkit_test_${name}
    LIBRARY_OUTPUT_DIRECTORY ${TOONKIT_STRESS_PLUGIN_DIR}/${name} CXX_VISIBILITY_PRESET hidden)
  add_dependencies(test_stress_plugin_boundary stress_plugin_${name})
  math(EXPR kind "${kind} + 1")
endforeach()
target_compile_definitions(test_stress_plugin_boundary PRIVATE TOONKIT_STRESS_PLUGIN_DIR="${TOONKIT_STRESS_PLUGIN_DIR}")

# Atomic writes: the toonkit command killed at random moments while it
# overwrites a PNG and an EXR, 200 times each (kill_writer.py).
add_test(NAME stress.atomic_writes
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/kill_writer.py $<TARGET_FILE:toonkit_cli>
                 ${CMAKE_CURRENT_BINARY_DIR}/kill_writer 200)
set_tests_properties(stress.atomic_writes PROPERTIES LABELS stress TIMEOUT 3600 ENVIRONMENT "TOONKIT_PLUGIN_PATH=")
