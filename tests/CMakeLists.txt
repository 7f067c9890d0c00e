add_subdirectory(cpp)

# An example plugin built against the installed package and loaded by the
# installed command.
add_test(NAME out_of_tree_plugin
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/test_out_of_tree_plugin.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
