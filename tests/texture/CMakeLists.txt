unfurl_test(texture_dependency_info_test LABEL texture SOURCES dependency_info_test.cpp LIBS unfurl_texture)
unfurl_test(texture_filters_test LABEL texture SOURCES filters_test.cpp LIBS unfurl_texture)
unfurl_test(texture_ppm_test LABEL texture SOURCES ppm_test.cpp LIBS unfurl_texture)
unfurl_test(texture_ppm_render_test LABEL texture SOURCES ppm_render_test.cpp LIBS unfurl_texture TBB::tbb)
unfurl_test(texture_raster_test LABEL texture SOURCES raster_test.cpp LIBS unfurl_texture)
unfurl_test(texture_surface_tracer_test LABEL texture SOURCES surface_tracer_test.cpp LIBS unfurl_texture unfurl_phantom)
unfurl_test(texture_render_test LABEL texture SOURCES render_test.cpp LIBS unfurl_texture unfurl_phantom TBB::tbb)
# Render outputs as OME-Zarr, checked with zarr-python by the volume tests' script.
unfurl_test(texture_render_zarr_test LABEL texture SOURCES render_zarr_test.cpp LIBS unfurl_texture nlohmann_json::nlohmann_json)
target_compile_definitions(texture_render_zarr_test PRIVATE
  UNFURL_ZARR_CHECK_STORE="${PROJECT_SOURCE_DIR}/tests/volume/zarr_check_store.py")
unfurl_test(texture_orientation_test LABEL texture SOURCES orientation_test.cpp LIBS unfurl_texture)
unfurl_test(texture_render_band_test LABEL texture SOURCES render_band_test.cpp LIBS unfurl_texture)
unfurl_test(texture_render_units_test LABEL texture SOURCES render_units_test.cpp LIBS unfurl_texture)
