unfurl_test(volume_dependency_info_test LABEL volume SOURCES dependency_info_test.cpp LIBS unfurl_volume)
# The phantom's font and slice source are internal: their tests see the module's private headers.
unfurl_test(volume_glyph_font_test LABEL volume SOURCES glyph_font_test.cpp LIBS unfurl_volume)
unfurl_test(volume_phantom_source_test LABEL volume SOURCES phantom_source_test.cpp LIBS unfurl_volume TBB::tbb)
target_include_directories(volume_glyph_font_test PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
target_include_directories(volume_phantom_source_test PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
