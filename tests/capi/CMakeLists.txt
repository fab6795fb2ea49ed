# The C API (libunfurl.so): the GoogleTest suites call it through unfurl/unfurl.h only (C++ helpers
# of the test support build the inputs); further tests check the exported symbols, build the C
# example, run the Python client and consumers of an installed tree.
function(unfurl_capi_test name source)
  unfurl_test(${name} LABEL capi SOURCES ${source} LIBS unfurl_c ${ARGN})
endfunction()
unfurl_capi_test(capi_context_test context_test.cpp)
unfurl_capi_test(capi_volume_test volume_test.cpp)
unfurl_capi_test(capi_mesh_test mesh_test.cpp)
unfurl_capi_test(capi_flatten_test flatten_test.cpp)
unfurl_capi_test(capi_render_test render_test.cpp unfurl_core)
unfurl_capi_test(capi_merge_test merge_test.cpp nlohmann_json::nlohmann_json)
unfurl_capi_test(capi_phantom_test phantom_test.cpp)
