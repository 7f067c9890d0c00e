cmake_minimum_required(VERSION 3.22)
project(toonkit VERSION 0.1.0 LANGUAGES CXX)

option(TOONKIT_PYTHON "Build the Python module" ON)
option(TOONKIT_TESTS "Build the tests" ON)
option(TOONKIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TOONKIT_TSAN "Build with ThreadSanitizer (not together with TOONKIT_SANITIZE)" OFF)
option(TOONKIT_BENCH "Build the benchmarks" ON)
option(TOONKIT_FUZZ "Build the libFuzzer targets (tests/stress/fuzz) and give everything libFuzzer's coverage instrumentation (clang)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

# The build tree mirrors the install tree, so libtoonkit finds its plugins at
# <libdir>/toonkit/plugins in both.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(TOONKIT_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/lib/toonkit/plugins)
set(TOONKIT_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/toonkit/plugins)

add_compile_options(-Wall -Wextra)
if(TOONKIT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TOONKIT_TSAN)
  if(TOONKIT_SANITIZE)
    message(FATAL_ERROR "TOONKIT_TSAN and TOONKIT_SANITIZE cannot be combined (ThreadSanitizer excludes AddressSanitizer)")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(TOONKIT_FUZZ)
  # Coverage for libFuzzer everywhere, so one ASan build (scripts/test_sanitizers.sh)
  # runs the test suite and the fuzzers (scripts/fuzz.sh): an executable
  # without libFuzzer gets the sanitizer runtime's no-op coverage hooks.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(OpenImageIO CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
if(TOONKIT_TSAN AND TBB_DIR MATCHES "^/usr/")
  # TSan sees only instrumented synchronisation: with Debian's libtbb12 every
  # parallel_for fork and join is invisible and reported as a race.
  message(WARNING "TOONKIT_TSAN with an uninstrumented TBB (${TBB_DIR}): expect false races; "
                  "scripts/build_onetbb_tsan.sh builds a TSan oneTBB (pass -DTBB_DIR=<its prefix>/lib/cmake/TBB)")
endif()
find_package(TinyGLTF CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)

include(ToonkitPlugin)

add_subdirectory(core)
add_subdirectory(compare)
add_subdirectory(plugins)
add_subdirectory(cli)
if(TOONKIT_PYTHON)
  add_subdirectory(python)
endif()
if(TOONKIT_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TOONKIT_BENCH)
  add_subdirectory(bench)
endif()

# Package config for out-of-tree plugins: find_package(toonkit) then
# toonkit_add_plugin(name file.cpp).
include(CMakePackageConfigHelpers)
install(EXPORT toonkitTargets NAMESPACE toonkit:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/toonkit)
configure_package_config_file(cmake/toonkitConfig.cmake.in ${CMAKE_BINARY_DIR}/toonkitConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/toonkit)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/toonkitConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/toonkitConfig.cmake ${CMAKE_BINARY_DIR}/toonkitConfigVersion.cmake
  cmake/ToonkitPlugin.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/toonkit)

# The last install step: `cmake --install` then writes install_manifest.txt
# into the build tree, and fails there, every file already installed, when
# the tree is read-only (a package build, a build shared read-only or owned
# by another user). There the manifest is left out, said so, and the install
# succeeds; a writable build tree gets it as before.
install(CODE "set(toonkit_build_dir \"${CMAKE_BINARY_DIR}\")" ALL_COMPONENTS)
install(CODE [[
  if(CMAKE_INSTALL_COMPONENT)
    set(toonkit_manifest "install_manifest_${CMAKE_INSTALL_COMPONENT}.txt")
  else()
    set(toonkit_manifest "install_manifest.txt")
  endif()
  execute_process(
    COMMAND sh -c "if [ -e \"$1/$2\" ]; then test -w \"$1/$2\"; else test -w \"$1\"; fi" sh "${toonkit_build_dir}" "${toonkit_manifest}"
    RESULT_VARIABLE toonkit_manifest_unwritable)
  if(toonkit_manifest_unwritable)
    message(STATUS "Not writing ${toonkit_build_dir}/${toonkit_manifest}: the build tree is read-only (the install is complete)")
    return()
  endif()
]] ALL_COMPONENTS)
