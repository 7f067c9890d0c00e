# The stress suite (issue 9): invariants, hard geometry, hard values and the
# kernels against double precision, each tests/stress/test_stress_*.cpp its
# own GoogleTest binary (label "stress"), like tests/cpp.
find_package(GTest CONFIG REQUIRED)
include(GoogleTest)
file(GLOB TOONKIT_STRESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_stress_*.cpp)
foreach(source ${TOONKIT_STRESS_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE toonkit GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json
                        OpenImageIO::OpenImageIO TBB::tbb)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/core/src)
  target_compile_definitions(${name} PRIVATE
    TOONKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TOONKIT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # They render through Registry::global(): the built-in plugins must exist.
  foreach(plugin toon flat phong depth_map normal_map sobel contour id_boundary silhouette crease border)
    add_dependencies(${name} toonkit_plugin_${plugin})
  endforeach()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS stress ENVIRONMENT "TOONKIT_PLUGIN_PATH=")
endforeach()

# The malformed-input corpus (make_malformed.py): at least 500 broken scenes
# and styles, each must give a clean one-line error from the toonkit command.
add_test(NAME stress.malformed_inputs
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_malformed.py check
                 ${CMAKE_CURRENT_BINARY_DIR}/malformed $<TARGET_FILE:toonkit_cli>)
set_tests_properties(stress.malformed_inputs PROPERTIES LABELS stress TIMEOUT 3600 ENVIRONMENT "TOONKIT_PLUGIN_PATH=")
