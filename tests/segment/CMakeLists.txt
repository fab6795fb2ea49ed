set(_seg_tests mesh io obj_io off_io stl_io ply_io tifxyz_io diagnostics cleanup normals phantom shared_data)
foreach(t ${_seg_tests})
  unfurl_test(segment_${t}_test LABEL segment SOURCES ${t}_test.cpp LIBS unfurl_segment)
endforeach()
