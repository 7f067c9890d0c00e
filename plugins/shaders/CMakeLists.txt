# One line per shader plugin.
toonkit_add_plugin(toon toon.cpp)
toonkit_add_plugin(flat flat.cpp)
toonkit_add_plugin(phong phong.cpp)
toonkit_add_plugin(depth_map depth_map.cpp)
toonkit_add_plugin(normal_map normal_map.cpp)
