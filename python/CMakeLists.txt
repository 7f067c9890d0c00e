# The Python module: toonkit._toonkit (pybind11) inside the `toonkit` package.
#
# The build tree holds a complete package in <build>/python/toonkit (the .py
# files are copied next to the extension), so PYTHONPATH=<build>/python is
# enough to import it; the tests run that way. `cmake --install` puts the same
# package where Debian's /usr/bin/python3 looks, with an RPATH to the
# installed libtoonkit.

# Debian's interpreter has numpy; the first python3 on the PATH may not.
foreach(var Python_EXECUTABLE Python3_EXECUTABLE PYTHON_EXECUTABLE)
  if(NOT DEFINED ${var})
    set(${var} /usr/bin/python3 CACHE FILEPATH "Python interpreter the module is built for")
  endif()
endforeach()
if(NOT PYTHON_EXECUTABLE STREQUAL Python3_EXECUTABLE)
  # pybind11's classic mode reads PYTHON_EXECUTABLE; follow the one given on
  # the command line (-DPython3_EXECUTABLE=...).
  set(PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE FILEPATH "" FORCE)
endif()
find_package(pybind11 CONFIG REQUIRED)

set(TOONKIT_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/toonkit)

file(GLOB TOONKIT_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no LTO; the module is a thin layer and builds share two cores.
pybind11_add_module(toonkit_python MODULE NO_EXTRAS ${TOONKIT_PYTHON_SOURCES})
target_link_libraries(toonkit_python PRIVATE toonkit toonkit_compare nlohmann_json::nlohmann_json)
set_target_properties(toonkit_python PROPERTIES
  OUTPUT_NAME _toonkit
  LIBRARY_OUTPUT_DIRECTORY ${TOONKIT_PYTHON_PACKAGE_DIR})
target_compile_definitions(toonkit_python PRIVATE TOONKIT_VERSION_STRING="${PROJECT_VERSION}")
# Frame.to_srgb8 quantizes with the PNG writer's table (core/src/io/srgb8.h,
# header-only), so its codes are the written file's.
target_include_directories(toonkit_python PRIVATE ${PROJECT_SOURCE_DIR}/core/src)

# The pure-Python part of the package, its type stubs (.pyi) and the PEP 561
# marker (py.typed, so mypy and editors read the stubs of an installed
# package), copied into the build tree at build time (so an edited file is
# picked up by the next build).
file(GLOB TOONKIT_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/toonkit/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/toonkit/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/toonkit/py.typed)
set(copied)
foreach(file ${TOONKIT_PYTHON_FILES})
  get_filename_component(name ${file} NAME)
  add_custom_command(OUTPUT ${TOONKIT_PYTHON_PACKAGE_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${file} ${TOONKIT_PYTHON_PACKAGE_DIR}/${name}
    DEPENDS ${file} VERBATIM)
  list(APPEND copied ${TOONKIT_PYTHON_PACKAGE_DIR}/${name})
endforeach()
add_custom_target(toonkit_python_files DEPENDS ${copied})
add_dependencies(toonkit_python toonkit_python_files)

# Install: Debian's layout. Prefix /usr: lib/python3/dist-packages (Debian's
# own packages); any other prefix (/usr/local by default):
# lib/python3.X/dist-packages, which Debian's interpreter searches under
# /usr/local.
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(default_python_dir lib/python3/dist-packages)
else()
  # PYTHON_VERSION_*: from pybind11's search for the interpreter.
  set(default_python_dir lib/python${PYTHON_VERSION_MAJOR}.${PYTHON_VERSION_MINOR}/dist-packages)
endif()
set(TOONKIT_PYTHON_INSTALL_DIR ${default_python_dir} CACHE PATH
  "Where the toonkit package is installed, relative to CMAKE_INSTALL_PREFIX")
set(install_package_dir ${TOONKIT_PYTHON_INSTALL_DIR}/toonkit)
file(RELATIVE_PATH module_to_lib ${CMAKE_INSTALL_PREFIX}/${install_package_dir}
  ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR})
set_target_properties(toonkit_python PROPERTIES INSTALL_RPATH "$ORIGIN/${module_to_lib}")
install(TARGETS toonkit_python LIBRARY DESTINATION ${install_package_dir})
install(FILES ${TOONKIT_PYTHON_FILES} DESTINATION ${install_package_dir})

# The C++ twin of the Python timing in bench/measure_overhead.py: the
# same render, timed from C++ (built on request only).
add_executable(toonkit_python_timing EXCLUDE_FROM_ALL bench/render_timing.cpp)
target_link_libraries(toonkit_python_timing PRIVATE toonkit)
