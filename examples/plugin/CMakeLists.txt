# An edge plugin built out of the tree, against an installed toonkit:
#   cmake -S examples/plugin -B build-plugin -DCMAKE_PREFIX_PATH=<toonkit prefix>
#   cmake --build build-plugin
#   toonkit render --plugin build-plugin/toonkit_depth_step.so --style examples/plugin/style.json
cmake_minimum_required(VERSION 3.22)
project(toonkit_example_plugin LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(toonkit CONFIG REQUIRED)
toonkit_add_plugin(depth_step depth_step.cpp)
set_target_properties(toonkit_plugin_depth_step PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
