unfurl_test(phantom_sheet_test LABEL phantom SOURCES sheet_test.cpp LIBS unfurl_phantom)
unfurl_test(phantom_volume_test LABEL phantom SOURCES phantom_volume_test.cpp LIBS unfurl_phantom)
# The text layout and the slice generator are internal: their tests see the module's private headers.
unfurl_test(phantom_text_layout_test LABEL phantom SOURCES text_layout_test.cpp LIBS unfurl_phantom)
unfurl_test(phantom_slices_test LABEL phantom SOURCES phantom_slices_test.cpp LIBS unfurl_phantom TBB::tbb)
target_include_directories(phantom_text_layout_test PRIVATE ${PROJECT_SOURCE_DIR}/phantom/src)
target_include_directories(phantom_slices_test PRIVATE ${PROJECT_SOURCE_DIR}/phantom/src)
