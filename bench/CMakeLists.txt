add_executable(bench_mesh_io mesh_io_bench.cpp)
target_link_libraries(bench_mesh_io PRIVATE unfurl_segment)
add_executable(bench_flatten flatten_bench.cpp)
target_link_libraries(bench_flatten PRIVATE unfurl_flatten)

# Compares with OpenVDB's BoxSampler directly: includes OpenVDB and the module's internal header.
add_executable(bench_volume_sampler volume_sampler_bench.cpp)
target_link_libraries(bench_volume_sampler PRIVATE unfurl_volume OpenVDB::openvdb)
target_include_directories(bench_volume_sampler PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
set_target_properties(bench_volume_sampler PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)

add_executable(bench_render render_bench.cpp)
target_link_libraries(bench_render PRIVATE unfurl_texture TBB::tbb)

# .vdb vs local zarr (blosc zstd) sampler throughput, cold and warm; writes its zarr store with c-blosc.
add_executable(bench_zarr zarr_bench.cpp)
target_link_libraries(bench_zarr PRIVATE unfurl_volume unfurl_blosc)
