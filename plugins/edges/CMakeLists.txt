# One line per edge plugin.
toonkit_add_plugin(sobel sobel.cpp)
toonkit_add_plugin(contour contour.cpp)
