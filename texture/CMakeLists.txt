unfurl_module(NAME unfurl_texture
  SOURCES
    src/dependency_info.cpp
    src/filters.cpp
    src/ppm.cpp
    src/ppm_render.cpp
    src/raster.cpp
    src/render.cpp
    src/render_output.cpp
    src/render_units.cpp
    src/surface_tracer.cpp
  PUBLIC_DEPS unfurl_flatten unfurl_volume unfurl_segment
  PRIVATE_DEPS unfurl_embree OpenEXR::OpenEXR TBB::tbb)
