unfurl_module(NAME unfurl_texture
  SOURCES
    src/dependency_info.cpp
    src/alignment.cpp
    src/composite.cpp
    src/filters.cpp
    src/merge.cpp
    src/ppm.cpp
    src/ppm_render.cpp
    src/raster.cpp
    src/render.cpp
    src/seam_metrics.cpp
    src/surface_tracer.cpp
  PUBLIC_DEPS unfurl_flatten unfurl_volume unfurl_segment
  PRIVATE_DEPS embree OpenEXR::OpenEXR TBB::tbb Eigen3::Eigen)
target_include_directories(unfurl_texture PRIVATE ${PROJECT_SOURCE_DIR}/segment/src)  # embree_support.hpp
