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
  PUBLIC_DEPS unfurl_core
  PRIVATE_DEPS OpenVDB::openvdb TBB::tbb TIFF::TIFF ZLIB::ZLIB nlohmann_json::nlohmann_json)
# OpenVDB's headers define template statics (type names, once-flags) that libopenvdb also holds:
# with hidden visibility the two copies diverge and openvdb::initialize() crashes. Keep default
# visibility in this module (it is linked statically; the exported API is filtered at the C library).
set_target_properties(unfurl_volume PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)
