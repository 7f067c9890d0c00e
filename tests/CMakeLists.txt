find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# toonkit_add_gtest(SOURCE LABEL): one GoogleTest binary per test file, so a
# part can be built and run alone (cmake --build B --target test_raster),
# with the repository and core/src on its include path and the built-in
# plugins built first (tests render through the registry).
function(toonkit_add_gtest source label)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE toonkit toonkit_compare GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json
                        OpenImageIO::OpenImageIO TBB::tbb)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/core/src)
  target_compile_definitions(${name} PRIVATE
    TOONKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TOONKIT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  get_property(plugins GLOBAL PROPERTY TOONKIT_PLUGIN_TARGETS)
  if(plugins)
    add_dependencies(${name} ${plugins})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label} ENVIRONMENT "TOONKIT_PLUGIN_PATH=")
endfunction()

add_subdirectory(cpp)

# An example plugin built against the installed package and loaded by the
# installed command.
add_test(NAME out_of_tree_plugin
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/test_out_of_tree_plugin.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})

# Reference tests: each tests/render/<case>/case.json is one ctest (label
# "render"), toonkit's render held against Blender's or POV-Ray's by
# run_render_tests.py; a failure leaves the images and the compare page in
# <build>/tests/render/<case>/. Needs the toonkit command and the plugins built.
file(GLOB TOONKIT_RENDER_CASES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/render/*/case.json)
foreach(case_json ${TOONKIT_RENDER_CASES})
  get_filename_component(case_dir ${case_json} DIRECTORY)
  get_filename_component(case ${case_dir} NAME)
  add_test(NAME render.${case}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/render/run_render_tests.py
                   --toonkit $<TARGET_FILE:toonkit_cli> --out ${CMAKE_CURRENT_BINARY_DIR}/render --case ${case})
  set_tests_properties(render.${case} PROPERTIES LABELS render TIMEOUT 600 ENVIRONMENT "TOONKIT_PLUGIN_PATH=")
endforeach()
add_subdirectory(stress)

# The Python tests (pytest) against the built tree: the build puts the
# package, extension included, in <build>/python/toonkit. Needs the module,
# the toonkit command and the plugins built.
if(TOONKIT_PYTHON)
  # -rs: pytest's summary names each skipped test and why (skip_reasons.py repeats it after ctest's).
  add_test(NAME python_tests COMMAND /usr/bin/python3 -m pytest -q -rs ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python_tests PROPERTIES TIMEOUT 1200 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;TOONKIT_CLI=$<TARGET_FILE:toonkit_cli>;TOONKIT_BUILD_DIR=${PROJECT_BINARY_DIR};TOONKIT_PLUGIN_PATH=")
endif()

# Blender opens the AOV EXR (Blender comes with `scripts/setup.sh --references`).
find_program(TOONKIT_BLENDER blender)
if(TOONKIT_BLENDER)
  add_test(NAME exr_in_blender
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/test_exr_in_blender.sh $<TARGET_FILE:toonkit_cli> ${TOONKIT_BLENDER})
  set_tests_properties(exr_in_blender PROPERTIES TIMEOUT 300 ENVIRONMENT "TOONKIT_PLUGIN_PATH=")
  # The Blender add-on (blender/addons/toonkit_blender) rendering in Blender headless, against
  # `toonkit render` of the same scene's glTF export and Freestyle (tests/blender/, label
  # "blender"; 60 to 125 s alone here). Needs the module, the command and the plugins built.
  if(TOONKIT_PYTHON)
    add_test(NAME blender_addon COMMAND /usr/bin/python3 -m pytest -q -rs ${CMAKE_CURRENT_SOURCE_DIR}/blender)
    set_tests_properties(blender_addon PROPERTIES LABELS blender TIMEOUT 600 ENVIRONMENT
      "PYTHONPATH=${PROJECT_BINARY_DIR}/python;TOONKIT_CLI=$<TARGET_FILE:toonkit_cli>;TOONKIT_BUILD_DIR=${PROJECT_BINARY_DIR};TOONKIT_PLUGIN_PATH=")
  endif()
else()
  message(WARNING "blender not found: the exr_in_blender and blender_addon tests are not registered (scripts/setup.sh --references installs it)")
endif()

# A skipped test says why: ctest shows only "Skipped" (and counts pytest's
# skips inside python_tests as a pass), so after every run skip_reasons.py
# prints each skip's reason from the tests' output in LastTest.log.
file(WRITE ${PROJECT_BINARY_DIR}/CTestCustom.cmake
     "set(CTEST_CUSTOM_POST_TEST \"/usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/skip_reasons.py "
     "${PROJECT_BINARY_DIR}/Testing/Temporary/LastTest.log\")\n")
