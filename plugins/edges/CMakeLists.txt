# One line per edge plugin.
toonkit_add_plugin(sobel sobel.cpp)
