unfurl_test(volume_dependency_info_test LABEL volume SOURCES dependency_info_test.cpp LIBS unfurl_volume)

# Slice sources (internal header volume/src/slice_source.hpp); the tests write their files with
# libtiff and zlib.
foreach(_source IN ITEMS tiff_source nrrd_source metaimage_source raw_reader slice_source)
  unfurl_test(volume_${_source}_test LABEL volume SOURCES ${_source}_test.cpp
              LIBS unfurl_volume TIFF::TIFF ZLIB::ZLIB)
  target_include_directories(volume_${_source}_test PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
endforeach()
