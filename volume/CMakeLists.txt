unfurl_module(NAME unfurl_volume
  SOURCES
    src/dependency_info.cpp
    src/ingest.cpp
    src/metaimage_source.cpp
    src/nrrd_source.cpp
    src/raw_reader.cpp
    src/sampler.cpp
    src/slice_source.cpp
    src/tiff_source.cpp
    src/volume_builder.cpp
    src/vdb_layout.cpp
    src/volume_file.cpp
    src/volume_slices.cpp
    src/ome_zarr.cpp
    src/zarr_array.cpp
    src/zarr_codecs.cpp
    src/zarr_image_writer.cpp
    src/zarr_ingest.cpp
    src/zarr_metadata.cpp
    src/zarr_store_cache.cpp
    src/zarr_store_http.cpp
    src/zarr_store_local.cpp
    src/zarr_volume.cpp
    src/zarr_write_support.cpp
    src/zarr_writer.cpp
  PUBLIC_DEPS unfurl_core
  PRIVATE_DEPS OpenVDB::openvdb TBB::tbb TIFF::TIFF ZLIB::ZLIB nlohmann_json::nlohmann_json
               CURL::libcurl unfurl_blosc unfurl_zstd)
target_compile_definitions(unfurl_volume PRIVATE UNFURL_ZARR_HTTP=1)  # URLs open through zarr_store_http.cpp
# OpenVDB's headers define template statics (type names, once-flags) that libopenvdb also holds:
# with hidden visibility the two copies diverge and openvdb::initialize() crashes. Keep default
# visibility in this module (it is linked statically; the exported API is filtered at the C library).
set_target_properties(unfurl_volume PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)
