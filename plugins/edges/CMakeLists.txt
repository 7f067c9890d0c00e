# One line per edge plugin.
toonkit_add_plugin(sobel sobel.cpp)
toonkit_add_plugin(contour contour.cpp)
toonkit_add_plugin(id_boundary id_boundary.cpp)
toonkit_add_plugin(silhouette silhouette.cpp)
toonkit_add_plugin(crease crease.cpp)
toonkit_add_plugin(border border.cpp)
toonkit_add_plugin(intersection intersection.cpp)
