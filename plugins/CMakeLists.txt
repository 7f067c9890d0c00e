add_subdirectory(shaders)
add_subdirectory(edges)
