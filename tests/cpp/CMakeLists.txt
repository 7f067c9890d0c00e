# Each tests/cpp/<stage>/test_*.cpp is its own GoogleTest binary
# (tests/CMakeLists.txt), named after the file; the folders mirror core/src,
# plugins/ and compare/ (docs/design.md, "Layout").
file(GLOB_RECURSE TOONKIT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${TOONKIT_TEST_SOURCES})
  toonkit_add_gtest(${source} unit)
endforeach()

# Test plugins for the registry's refusals (plugin/fixtures/), each in its own folder so a test
# points TOONKIT_PLUGIN_PATH (or load_path) at exactly what it needs.
set(TOONKIT_TEST_PLUGIN_DIR ${PROJECT_BINARY_DIR}/test_plugins)
foreach(name wrong_abi not_a_plugin missing_abi_table missing_entry throwing_edge duplicate_a)
  add_library(test_plugin_${name} MODULE plugin/fixtures/${name}.cpp)
  target_link_libraries(test_plugin_${name} PRIVATE toonkit)
  set_target_properties(test_plugin_${name} PROPERTIES PREFIX "" OUTPUT_NAME toonkit_${name}
    LIBRARY_OUTPUT_DIRECTORY ${TOONKIT_TEST_PLUGIN_DIR}/${name} CXX_VISIBILITY_PRESET hidden)
endforeach()
# The same source again under another file name, in another folder.
add_library(test_plugin_duplicate_b MODULE plugin/fixtures/duplicate_a.cpp)
target_link_libraries(test_plugin_duplicate_b PRIVATE toonkit)
set_target_properties(test_plugin_duplicate_b PROPERTIES PREFIX "" OUTPUT_NAME toonkit_duplicate_b
  LIBRARY_OUTPUT_DIRECTORY ${TOONKIT_TEST_PLUGIN_DIR}/duplicate_b CXX_VISIBILITY_PRESET hidden)
# The same library built as by another toolchain (plugin/fixtures/other_toolchain.cpp): one per
# value of PluginAbi the registry compares.
set(TOONKIT_OTHER_TOOLCHAIN_FIXTURES "")
foreach(variant gxx_abi cxx11_abi sizeof_render_context sizeof_frame_view sizeof_plugin_info sizeof_plugin_entry
        sizeof_param_spec sizeof_params sizeof_plane sizeof_image_rgba sizeof_polyline sizeof_pass_report)
  set(target test_plugin_other_${variant})
  add_library(${target} MODULE plugin/fixtures/other_toolchain.cpp)
  target_link_libraries(${target} PRIVATE toonkit)
  set_target_properties(${target} PROPERTIES PREFIX "" OUTPUT_NAME toonkit_other_${variant}
    LIBRARY_OUTPUT_DIRECTORY ${TOONKIT_TEST_PLUGIN_DIR}/other_${variant} CXX_VISIBILITY_PRESET hidden)
  if(variant STREQUAL "gxx_abi" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -fabi-version=11 -Wno-abi)
  elseif(variant STREQUAL "gxx_abi")
    # Clang (the sanitizer builds) has no -fabi-version: the fixture states
    # the same value GCC's -fabi-version=11 gives.
    target_compile_options(${target} PRIVATE -U__GXX_ABI_VERSION -D__GXX_ABI_VERSION=1011 -Wno-builtin-macro-redefined)
  elseif(variant STREQUAL "cxx11_abi")
    target_compile_definitions(${target} PRIVATE _GLIBCXX_USE_CXX11_ABI=0)
  else()
    target_compile_definitions(${target} PRIVATE TOONKIT_FIXTURE_WRONG_SIZE=${variant})
  endif()
  list(APPEND TOONKIT_OTHER_TOOLCHAIN_FIXTURES ${target})
endforeach()
if(TARGET test_registry)
  add_dependencies(test_registry test_plugin_wrong_abi test_plugin_not_a_plugin test_plugin_missing_abi_table
                   test_plugin_missing_entry
                   test_plugin_throwing_edge test_plugin_duplicate_a test_plugin_duplicate_b
                   ${TOONKIT_OTHER_TOOLCHAIN_FIXTURES})
  target_compile_definitions(test_registry PRIVATE TOONKIT_TEST_PLUGIN_DIR="${TOONKIT_TEST_PLUGIN_DIR}")
endif()

# plugin.h and what it includes are the plugin SDK: none of the rasterizer's internals.
add_test(NAME plugin_sdk_includes
         COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/core/include
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/plugin/sdk_includes.cmake)
set_tests_properties(plugin_sdk_includes PROPERTIES LABELS unit)
# Image-space detectors and line generators are separate bases: overriding the other's method does not compile.
add_test(NAME plugin_sdk_wrong_method
         COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/core/include
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/plugin/sdk_misuse.cmake)
set_tests_properties(plugin_sdk_wrong_method PROPERTIES LABELS unit)
