# One line per shader plugin.
toonkit_add_plugin(toon toon.cpp)
