# The ctest plugin_sdk_wrong_method: an image-space detector that overrides
# lines(), or a line generator that overrides detect(), does not compile
# (before the two bases were split it compiled and drew nothing). A
# well-formed detector is compiled first, so a failure is the misuse's.
#   cmake -DCXX=<compiler> -DINCLUDE_DIR=<core/include> -DWORK_DIR=<dir> -P sdk_misuse.cmake
function(compile_snippet name body out_status out_errors)
  file(WRITE ${WORK_DIR}/${name}.cpp "#include \"toonkit/plugin.h\"\nusing namespace toonkit;\n${body}\n")
  execute_process(COMMAND ${CXX} -std=c++20 -DGLM_FORCE_XYZW_ONLY -I${INCLUDE_DIR} -fsyntax-only
                          ${WORK_DIR}/${name}.cpp
                  RESULT_VARIABLE status ERROR_VARIABLE errors OUTPUT_QUIET)
  set(${out_status} ${status} PARENT_SCOPE)
  set(${out_errors} "${errors}" PARENT_SCOPE)
endfunction()

compile_snippet(sdk_right_method
  "struct Right final : EdgeDetector { void detect(const RenderContext&, const Rect&, Plane&) const override {} };"
  status errors)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "a well-formed detector does not compile:\n${errors}")
endif()
compile_snippet(sdk_detector_with_lines
  "struct Wrong final : EdgeDetector { void lines(const RenderContext&, std::vector<Polyline>&) const override {} };"
  status errors)
if(status EQUAL 0 OR NOT errors MATCHES "override")
  message(FATAL_ERROR "an EdgeDetector overriding lines() compiled (status ${status}):\n${errors}")
endif()
compile_snippet(sdk_generator_with_detect
  "struct Wrong final : LineGenerator { void detect(const RenderContext&, const Rect&, Plane&) const override {} };"
  status errors)
if(status EQUAL 0 OR NOT errors MATCHES "override")
  message(FATAL_ERROR "a LineGenerator overriding detect() compiled (status ${status}):\n${errors}")
endif()
message(STATUS "overriding the wrong method is a compile error")
