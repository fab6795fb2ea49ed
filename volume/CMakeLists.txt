unfurl_module(NAME unfurl_volume
  SOURCES
    src/dependency_info.cpp
  PUBLIC_DEPS unfurl_core
  PRIVATE_DEPS OpenVDB::openvdb TBB::tbb)
