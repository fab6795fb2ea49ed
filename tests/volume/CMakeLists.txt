unfurl_test(volume_dependency_info_test LABEL volume SOURCES dependency_info_test.cpp LIBS unfurl_volume)
unfurl_test(volume_sampler_test LABEL volume SOURCES sampler_test.cpp LIBS unfurl_volume)
unfurl_test(volume_builder_test LABEL volume SOURCES volume_builder_test.cpp LIBS unfurl_volume)
# Writes files with OpenVDB directly (foreign grids): links it.
unfurl_test(volume_file_test LABEL volume SOURCES volume_file_test.cpp LIBS unfurl_volume OpenVDB::openvdb)
set_target_properties(volume_file_test PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)
