# Each tests/cpp/test_*.cpp is its own GoogleTest binary, so a part can be
# built and run alone (cmake --build B --target test_raster).
find_package(GTest CONFIG REQUIRED)
include(GoogleTest)
file(GLOB TOONKIT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${TOONKIT_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE toonkit GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json
                        OpenImageIO::OpenImageIO TBB::tbb)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/core/src)
  target_compile_definitions(${name} PRIVATE
    TOONKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TOONKIT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "TOONKIT_PLUGIN_PATH=")
endforeach()
