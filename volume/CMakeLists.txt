unfurl_module(NAME unfurl_volume
  SOURCES
    src/dependency_info.cpp
    src/metaimage_source.cpp
    src/nrrd_source.cpp
    src/raw_reader.cpp
    src/slice_source.cpp
    src/tiff_source.cpp
  PUBLIC_DEPS unfurl_core
  PRIVATE_DEPS OpenVDB::openvdb TBB::tbb TIFF::TIFF ZLIB::ZLIB nlohmann_json::nlohmann_json)
