unfurl_test(texture_dependency_info_test LABEL texture SOURCES dependency_info_test.cpp LIBS unfurl_texture)
unfurl_test(texture_filters_test LABEL texture SOURCES filters_test.cpp LIBS unfurl_texture)
unfurl_test(texture_ppm_test LABEL texture SOURCES ppm_test.cpp LIBS unfurl_texture)
unfurl_test(texture_surface_tracer_test LABEL texture SOURCES surface_tracer_test.cpp LIBS unfurl_texture)
