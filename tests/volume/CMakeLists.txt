unfurl_test(volume_dependency_info_test LABEL volume SOURCES dependency_info_test.cpp LIBS unfurl_volume)
unfurl_test(volume_sampler_test LABEL volume SOURCES sampler_test.cpp LIBS unfurl_volume)
unfurl_test(volume_builder_test LABEL volume SOURCES volume_builder_test.cpp LIBS unfurl_volume)
# Writes files with OpenVDB directly (foreign grids): links it.
unfurl_test(volume_file_test LABEL volume NO_PCH SOURCES volume_file_test.cpp LIBS unfurl_volume OpenVDB::openvdb)
set_target_properties(volume_file_test PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)

# Slice sources (internal header volume/src/slice_source.hpp); the tests write their files with
# libtiff and zlib.
foreach(_source IN ITEMS tiff_source nrrd_source metaimage_source raw_reader slice_source)
  unfurl_test(volume_${_source}_test LABEL volume SOURCES ${_source}_test.cpp
              LIBS unfurl_volume TIFF::TIFF ZLIB::ZLIB)
  target_include_directories(volume_${_source}_test PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
endforeach()
unfurl_test(volume_ingest_test LABEL volume SOURCES ingest_test.cpp LIBS unfurl_volume)
# The .vdb layout check (internal header volume/src/vdb_layout.hpp) on files OpenVDB writes.
unfurl_test(volume_vdb_layout_test LABEL volume NO_PCH SOURCES vdb_layout_test.cpp LIBS unfurl_volume OpenVDB::openvdb)
target_include_directories(volume_vdb_layout_test PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
set_target_properties(volume_vdb_layout_test PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)

# Zarr stores (internal header volume/src/zarr_store.hpp). The HTTP tests start
# tests/volume/zarr_http_server.py on 127.0.0.1 and talk to its control endpoints with libcurl.
unfurl_test(volume_zarr_store_http_test LABEL volume SOURCES zarr_store_http_test.cpp
            LIBS unfurl_volume CURL::libcurl nlohmann_json::nlohmann_json)
target_include_directories(volume_zarr_store_http_test PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
target_compile_definitions(volume_zarr_store_http_test PRIVATE
  UNFURL_ZARR_HTTP_SERVER="${CMAKE_CURRENT_SOURCE_DIR}/zarr_http_server.py")
# The OME-Zarr writer, read back by zarr-python (/usr/bin/python3; skips when zarr is missing).
unfurl_test(volume_zarr_writer_test LABEL volume SOURCES zarr_writer_test.cpp
            LIBS unfurl_volume nlohmann_json::nlohmann_json)
target_compile_definitions(volume_zarr_writer_test PRIVATE
  UNFURL_ZARR_CHECK_STORE="${CMAKE_CURRENT_SOURCE_DIR}/zarr_check_store.py")
# The Zarr reader (internal headers volume/src/zarr_*.hpp) on stores written by zarr-python and by
# tests/volume/zarr_v3_writer.py (run by the test through /usr/bin/python3; skipped without zarr).
unfurl_test(volume_zarr_reader_test LABEL volume SOURCES zarr_reader_test.cpp
            LIBS unfurl_volume unfurl_zstd nlohmann_json::nlohmann_json)
target_include_directories(volume_zarr_reader_test PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
target_compile_definitions(volume_zarr_reader_test PRIVATE UNFURL_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
