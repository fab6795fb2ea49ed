unfurl_module(NAME unfurl_volume
  SOURCES
    src/dependency_info.cpp
    src/glyph_font.cpp
    src/ingest.cpp
    src/metaimage_source.cpp
    src/nrrd_source.cpp
    src/phantom_source.cpp
    src/phantom_volume.cpp
    src/raw_reader.cpp
    src/sampler.cpp
    src/slice_source.cpp
    src/tiff_source.cpp
    src/volume_builder.cpp
    src/vdb_layout.cpp
    src/volume_file.cpp
    src/ome_zarr.cpp
    src/zarr_array.cpp
    src/zarr_codecs.cpp
    src/zarr_metadata.cpp
    src/zarr_store_local.cpp
    src/zarr_volume.cpp
  PUBLIC_DEPS unfurl_core unfurl_segment
  PRIVATE_DEPS OpenVDB::openvdb TBB::tbb TIFF::TIFF ZLIB::ZLIB nlohmann_json::nlohmann_json
               unfurl_blosc unfurl_zstd)
# The HTTP zarr store (zarr_store_http.cpp, another branch): URLs open through it when present.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/zarr_store_http.cpp)
  target_compile_definitions(unfurl_volume PRIVATE UNFURL_ZARR_HTTP=1)
endif()
# OpenVDB's headers define template statics (type names, once-flags) that libopenvdb also holds:
# with hidden visibility the two copies diverge and openvdb::initialize() crashes. Keep default
# visibility in this module (it is linked statically; the exported API is filtered at the C library).
set_target_properties(unfurl_volume PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)
