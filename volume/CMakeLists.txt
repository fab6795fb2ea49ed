unfurl_module(NAME unfurl_volume
  SOURCES
    src/dependency_info.cpp
    src/glyph_font.cpp
    src/phantom_source.cpp
    src/phantom_volume.cpp
  PUBLIC_DEPS unfurl_core unfurl_segment
  PRIVATE_DEPS OpenVDB::openvdb TBB::tbb)
