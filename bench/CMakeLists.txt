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

# Time and peak RSS of ABF++, LSCM, isometric and OBJ write + read from 100 k to 10 M faces: table,
# CSV and a log-log PNG.
add_executable(bench_flatten_growth flatten_growth_bench.cpp)
target_link_libraries(bench_flatten_growth PRIVATE unfurl_flatten unfurl_phantom)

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

# The phantom rendered from OME-Zarr (local, cold and warm, peak RSS per output size; loopback
# HTTP with 1 and 16 transfers) beside the same render from .vdb.
add_executable(bench_zarr_render zarr_render_bench.cpp)
target_link_libraries(bench_zarr_render PRIVATE unfurl_texture unfurl_phantom)
target_compile_definitions(bench_zarr_render PRIVATE
  UNFURL_ZARR_HTTP_SERVER="${PROJECT_SOURCE_DIR}/tests/volume/zarr_http_server.py")

# Short runs of the benchmarks whose reports must show what they compare (label bench): the cold
# sampler beside the warm one, the iostream baseline with the same repeats as unfurl's reader,
# other tools' figures marked as quoted. They check the report's shape, never a time.
if(UNFURL_BUILD_TESTS)
  add_test(NAME bench_volume_sampler_reports_cold_beside_warm COMMAND bench_volume_sampler 1 lines)
  set_tests_properties(bench_volume_sampler_reports_cold_beside_warm PROPERTIES LABELS bench
    PASS_REGULAR_EXPRESSION "unfurl warm +unfurl cold.*cold: a new sampler per pass.*\nlines +[0-9]+ +[0-9.]+ +[0-9.]+"
    FAIL_REGULAR_EXPRESSION "MISMATCH")
  add_test(NAME bench_mesh_io_gives_the_baseline_the_same_repeats
    COMMAND bench_mesh_io 2000 ${CMAKE_CURRENT_BINARY_DIR}/mesh_io_smoke)
  set_tests_properties(bench_mesh_io_gives_the_baseline_the_same_repeats PROPERTIES LABELS bench
    PASS_REGULAR_EXPRESSION "read  sheet.obj \\(unfurl, best of 3\\).*read  sheet.obj \\(iostream baseline, best of 3\\)"
    FAIL_REGULAR_EXPRESSION "!! read")
  add_test(NAME bench_flatten_labels_other_tools_figures_as_quoted
    COMMAND bench_flatten --max-faces 2000 --methods lscm --shared ${CMAKE_CURRENT_BINARY_DIR}/no-shared-data)
  set_tests_properties(bench_flatten_labels_other_tools_figures_as_quoted PROPERTIES LABELS bench
    PASS_REGULAR_EXPRESSION "Baselines QUOTED, not measured by this benchmark.*\\[quoted\\] 1 M-face sheet, ABF\\+\\+: OpenABF")
  # Two small sizes: a growth exponent from the previous size, the allocation named, no failed run.
  add_test(NAME bench_flatten_growth_reports_the_exponent_and_the_allocation
    COMMAND bench_flatten_growth --sizes 2000,8000 --methods lscm,obj
            --csv ${CMAKE_CURRENT_BINARY_DIR}/growth_smoke.csv --plot ${CMAKE_CURRENT_BINARY_DIR}/growth_smoke.png)
  set_tests_properties(bench_flatten_growth_reports_the_exponent_and_the_allocation PROPERTIES LABELS bench
    PASS_REGULAR_EXPRESSION "Large allocations: .*\n +[0-9]+ +[0-9]+ lscm +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9]+ +-?[0-9.]+ "
    FAIL_REGULAR_EXPRESSION "failed:|READ BACK DIFFERS")
  add_test(NAME bench_flatten_growth_stages_list_when_each_stage_began
    COMMAND bench_flatten_growth --sizes 2000 --methods lscm --stages)
  set_tests_properties(bench_flatten_growth_stages_list_when_each_stage_began PROPERTIES LABELS bench
    PASS_REGULAR_EXPRESSION "stages \\(seconds from the start\\): checking topology [0-9.]+; .*lscm: factorizing [0-9.]+; lscm: solving [0-9.]+; .*[0-9.]+ end"
    FAIL_REGULAR_EXPRESSION "failed:")
endif()
