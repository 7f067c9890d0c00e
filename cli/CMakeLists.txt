file(GLOB TOONKIT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(toonkit_cli ${TOONKIT_CLI_SOURCES})
set_target_properties(toonkit_cli PROPERTIES OUTPUT_NAME toonkit
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(toonkit_cli PRIVATE toonkit toonkit_compare TBB::tbb CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(toonkit_cli PRIVATE TOONKIT_VERSION_STRING="${PROJECT_VERSION}")
# `render --scheduler` runs the Python package (toonkit.distributed) with this interpreter
# (TOONKIT_PYTHON in the environment overrides it).
if(Python3_EXECUTABLE)
  set(toonkit_cli_python ${Python3_EXECUTABLE})
else()
  set(toonkit_cli_python python3)
endif()
target_compile_definitions(toonkit_cli PRIVATE TOONKIT_PYTHON_EXECUTABLE="${toonkit_cli_python}")
install(TARGETS toonkit_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
