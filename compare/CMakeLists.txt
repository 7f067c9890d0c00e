# libtoonkit_compare: the metrics of `toonkit compare` and its HTML report
# (docs/design.md, "Metrics"), a tool on top of the core: the render library
# does not need it, the command line, the Python module and the tests do.
add_library(toonkit_compare SHARED src/compare.cpp src/compare_report.cpp src/temporal.cpp)
add_library(toonkit::compare ALIAS toonkit_compare)
target_include_directories(toonkit_compare PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(toonkit_compare PUBLIC toonkit)
target_compile_options(toonkit_compare PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
set_target_properties(toonkit_compare PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME compare)
install(TARGETS toonkit_compare EXPORT toonkitTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/toonkit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
