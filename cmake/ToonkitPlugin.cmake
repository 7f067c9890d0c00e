# toonkit_add_plugin(NAME SOURCE): one plugin, one .cpp, one shared library
# named toonkit_NAME.so, placed where the registry finds it. Works in the tree
# and, after find_package(toonkit), out of it (there the library goes to the
# current binary folder; point TOONKIT_PLUGIN_PATH at it or load it by path).
function(toonkit_add_plugin name source)
  set(target toonkit_plugin_${name})
  add_library(${target} MODULE ${source})
  # Tests that render through the registry depend on every plugin target.
  set_property(GLOBAL APPEND PROPERTY TOONKIT_PLUGIN_TARGETS ${target})
  if(TARGET toonkit::toonkit)
    target_link_libraries(${target} PRIVATE toonkit::toonkit)
  else()
    target_link_libraries(${target} PRIVATE toonkit)
  endif()
  # libtoonkit loads the ray-query module at run time (toonkit/raytrace.h),
  # for the plugins whose work uses it: built with them.
  if(TARGET toonkit_raytrace)
    add_dependencies(${target} toonkit_raytrace)
  endif()
  set_target_properties(${target} PROPERTIES
    PREFIX ""
    OUTPUT_NAME toonkit_${name}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  if(DEFINED TOONKIT_PLUGIN_OUTPUT_DIR)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${TOONKIT_PLUGIN_OUTPUT_DIR})
  endif()
  if(DEFINED TOONKIT_PLUGIN_INSTALL_DIR)
    install(TARGETS ${target} LIBRARY DESTINATION ${TOONKIT_PLUGIN_INSTALL_DIR})
  endif()
endfunction()
