add_executable(unfurl main.cpp)
target_link_libraries(unfurl PRIVATE unfurl_texture)
