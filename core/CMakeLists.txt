# libtoonkit: every .cpp under src/, in a folder per stage of the frame
# (docs/design.md, "Layout"). Private headers are included by their path
# under src/ ("memory/pixel_pool.h"), public ones as "toonkit/...".
file(GLOB_RECURSE TOONKIT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(toonkit SHARED ${TOONKIT_CORE_SOURCES})
add_library(toonkit::toonkit ALIAS toonkit)
target_include_directories(toonkit PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(toonkit PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
find_package(OpenEXR CONFIG REQUIRED)  # for toonkit_exr.so, below
find_package(PNG REQUIRED)
target_link_libraries(toonkit
  PUBLIC glm::glm
  PRIVATE PNG::PNG TBB::tbb TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
          Threads::Threads ${CMAKE_DL_LIBS})
target_compile_definitions(toonkit PUBLIC GLM_FORCE_XYZW_ONLY)
# The same expression gives the same bits wherever it is inlined, also when
# the build targets a processor with FMA (-march=...): the rasterizer relies
# on it (raster/, clip_position).
target_compile_options(toonkit PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
set_target_properties(toonkit PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME toonkit)
install(TARGETS toonkit EXPORT toonkitTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/toonkit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# toonkit_add_module(NAME SOURCE): a module that libtoonkit loads on first
# use (src/support/modules.h), at <libdir>/toonkit/NAME.so in the build and
# install trees alike, beside the plugin folder.
function(toonkit_add_module name source)
  add_library(${name} MODULE ${source})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  set_target_properties(${name} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_LIBRARY_OUTPUT_DIRECTORY}/toonkit)
  install(TARGETS ${name} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/toonkit)
endfunction()

# OpenImageIO, loaded when an image needs it (src/io/oiio_module.h says why).
toonkit_add_module(toonkit_oiio oiio/oiio_module.cpp)
target_link_libraries(toonkit_oiio PRIVATE OpenImageIO::OpenImageIO)
add_dependencies(toonkit toonkit_oiio)

# OpenEXR, loaded the first time an EXR is written (src/io/exr_module.h says why).
toonkit_add_module(toonkit_exr exr/exr_module.cpp)
target_link_libraries(toonkit_exr PRIVATE OpenEXR::OpenEXR)
add_dependencies(toonkit toonkit_exr)

# Embree, loaded the first time a ray-query structure is built
# (toonkit/raytrace.h says why).
find_package(embree 3 REQUIRED)
toonkit_add_module(toonkit_raytrace raytrace/raytrace_module.cpp)
target_link_libraries(toonkit_raytrace PRIVATE toonkit embree TBB::tbb)
target_compile_options(toonkit_raytrace PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
