add_executable(bench_mesh_io mesh_io_bench.cpp)
target_link_libraries(bench_mesh_io PRIVATE unfurl_segment unfurl_phantom)
add_executable(bench_flatten flatten_bench.cpp)
target_link_libraries(bench_flatten PRIVATE unfurl_flatten unfurl_phantom)

# Compares with OpenVDB's BoxSampler directly: includes OpenVDB and the module's internal header.
add_executable(bench_volume_sampler volume_sampler_bench.cpp)
target_link_libraries(bench_volume_sampler PRIVATE unfurl_volume OpenVDB::openvdb)
target_include_directories(bench_volume_sampler PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
set_target_properties(bench_volume_sampler PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)

add_executable(bench_render render_bench.cpp)
target_link_libraries(bench_render PRIVATE unfurl_texture unfurl_phantom TBB::tbb)

add_executable(bench_flatten_quality flatten_quality_bench.cpp)
target_link_libraries(bench_flatten_quality PRIVATE unfurl_flatten unfurl_phantom)

# Zarr: ingest to OME-Zarr beside .vdb (time, peak RSS) and HTTP loopback fetches with 1 and 16
# transfers in flight (the test tree's Python server; the store interface is internal).
add_executable(bench_zarr zarr_bench.cpp)
target_link_libraries(bench_zarr PRIVATE unfurl_volume)
target_include_directories(bench_zarr PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
target_compile_definitions(bench_zarr PRIVATE
  UNFURL_ZARR_HTTP_SERVER="${PROJECT_SOURCE_DIR}/tests/volume/zarr_http_server.py")

# .vdb vs local zarr (blosc zstd) sampler throughput, cold and warm; writes its zarr store with c-blosc.
add_executable(bench_zarr_sampler zarr_sampler_bench.cpp)
target_link_libraries(bench_zarr_sampler PRIVATE unfurl_volume unfurl_blosc)
