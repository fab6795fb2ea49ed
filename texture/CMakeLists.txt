unfurl_module(NAME unfurl_texture
  SOURCES
    src/dependency_info.cpp
    src/raster.cpp
  PUBLIC_DEPS unfurl_flatten unfurl_volume
  PRIVATE_DEPS embree OpenEXR::OpenEXR TBB::tbb)
