unfurl_test(flatten_dependency_info_test LABEL flatten SOURCES dependency_info_test.cpp LIBS unfurl_flatten)
set(_flatten_tests abf abf_plus_plus error_images flatten isometric lscm lscm_spectral mass_spring metrics slim sparse_cholesky untangle uv_map)
foreach(t ${_flatten_tests})
  unfurl_test(flatten_${t}_test LABEL flatten SOURCES ${t}_test.cpp LIBS unfurl_flatten)
endforeach()
# sparse_cholesky is internal: its test sees the module's private headers and Eigen.
target_include_directories(flatten_sparse_cholesky_test PRIVATE ${PROJECT_SOURCE_DIR}/flatten/src)
target_link_libraries(flatten_sparse_cholesky_test PRIVATE Eigen3::Eigen unfurl_cholmod)
target_include_directories(flatten_untangle_test PRIVATE ${PROJECT_SOURCE_DIR}/flatten/src)
# BLAS thread control is internal too; its flatten() case uses the bench's scroll sheet.
unfurl_test(flatten_blas_threads_test LABEL flatten SOURCES blas_threads_test.cpp
            LIBS unfurl_flatten unfurl_phantom Eigen3::Eigen)
target_include_directories(flatten_blas_threads_test PRIVATE ${PROJECT_SOURCE_DIR}/flatten/src)
target_link_libraries(flatten_blas_threads_test PRIVATE ${CMAKE_DL_LIBS})
target_link_libraries(flatten_metrics_test PRIVATE TBB::tbb)
target_link_libraries(flatten_error_images_test PRIVATE nlohmann_json::nlohmann_json)
target_link_libraries(flatten_flatten_test PRIVATE TBB::tbb)
# Developable fixtures: patches of the phantom's spiral sheet.
target_link_libraries(flatten_flatten_test PRIVATE unfurl_phantom)
target_link_libraries(flatten_mass_spring_test PRIVATE unfurl_phantom)
# The symmetric Dirichlet energy's derivatives are internal: checked against finite differences.
unfurl_test(flatten_symmetric_dirichlet_test LABEL flatten SOURCES symmetric_dirichlet_test.cpp LIBS unfurl_flatten Eigen3::Eigen TBB::tbb)
target_include_directories(flatten_symmetric_dirichlet_test PRIVATE ${PROJECT_SOURCE_DIR}/flatten/src)
