unfurl_test(merge_alignment_test LABEL merge SOURCES alignment_test.cpp LIBS unfurl_merge)
unfurl_test(merge_seam_metrics_test LABEL merge SOURCES seam_metrics_test.cpp LIBS unfurl_merge)
unfurl_test(merge_merge_test LABEL merge SOURCES merge_test.cpp LIBS unfurl_merge unfurl_phantom)
unfurl_test(merge_composite_test LABEL merge SOURCES composite_test.cpp LIBS unfurl_merge TBB::tbb)
