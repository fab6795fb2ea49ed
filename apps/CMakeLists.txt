add_executable(unfurl main.cpp cli.cpp command_info.cpp command_phantom.cpp command_flatten.cpp command_compare.cpp command_ingest.cpp command_render.cpp command_overlap.cpp render_args.cpp command_merge.cpp volume_args.cpp)
target_link_libraries(unfurl PRIVATE unfurl_texture unfurl_volume unfurl_segment unfurl_core nlohmann_json::nlohmann_json TBB::tbb)
