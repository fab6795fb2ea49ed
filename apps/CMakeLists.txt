# The CLI's shared plumbing (argument parsing, progress bar, help, the render options and the render,
# ppm import and merge commands' flows): one static library used by `unfurl` and by `unfurl-mpi`.
add_library(unfurl_cli_common STATIC cli.cpp help.cpp huge_pages.cpp render_args.cpp command_render.cpp command_ppm.cpp command_merge.cpp volume_args.cpp)
target_include_directories(unfurl_cli_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(unfurl_cli_common PUBLIC unfurl_merge unfurl_texture unfurl_flatten unfurl_volume unfurl_segment unfurl_core
  nlohmann_json::nlohmann_json TBB::tbb)

add_executable(unfurl main.cpp command_info.cpp command_phantom.cpp command_demo.cpp phantom_common.cpp command_flatten.cpp command_metrics.cpp metrics_report.cpp command_compare.cpp command_ingest.cpp command_ingest_zarr.cpp command_overlap.cpp)
target_link_libraries(unfurl PRIVATE unfurl_cli_common unfurl_phantom unfurl_merge unfurl_texture unfurl_flatten unfurl_volume unfurl_segment unfurl_core nlohmann_json::nlohmann_json TBB::tbb)

# unfurl-mpi: the distributed render (Open MPI). Only here does mpi.h appear; without MPI it is
# not built and nothing else changes.
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  add_subdirectory(mpi)
endif()
