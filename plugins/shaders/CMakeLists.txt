# One line per shader plugin.
toonkit_add_plugin(toon toon.cpp)
target_sources(toonkit_plugin_toon PRIVATE occlusion.cpp)  # its shadow rays
toonkit_add_plugin(flat flat.cpp)
toonkit_add_plugin(phong phong.cpp)
toonkit_add_plugin(depth_map depth_map.cpp)
toonkit_add_plugin(normal_map normal_map.cpp)

# Cast shadows are Embree ray queries; only toon needs them.
find_package(embree 3 REQUIRED)
target_link_libraries(toonkit_plugin_toon PRIVATE embree)
