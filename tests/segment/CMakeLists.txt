set(_seg_tests mesh io topology repair obj_io off_io stl_io ply_io tifxyz_io diagnostics cleanup normals overlap shared_data)
foreach(t ${_seg_tests})
  unfurl_test(segment_${t}_test LABEL segment SOURCES ${t}_test.cpp LIBS unfurl_segment)
endforeach()
target_link_libraries(segment_tifxyz_io_test PRIVATE TIFF::TIFF nlohmann_json::nlohmann_json)
target_link_libraries(segment_overlap_test PRIVATE TBB::tbb)
# The phantom's segments are this test's fixture (two neighbouring cuts of one sheet).
target_link_libraries(segment_overlap_test PRIVATE unfurl_phantom)
