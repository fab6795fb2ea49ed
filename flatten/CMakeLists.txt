unfurl_module(NAME unfurl_flatten
  SOURCES
    src/abf.cpp
    src/abf_plus_plus.cpp
    src/abf_system.cpp
    src/blas_threads.cpp
    src/dependency_info.cpp
    src/error_images.cpp
    src/flatten.cpp
    src/flatten_topology.cpp
    src/isometric.cpp
    src/lscm.cpp
    src/lscm_pins.cpp
    src/lscm_pinned.cpp
    src/lscm_spectral.cpp
    src/mass_spring.cpp
    src/metrics.cpp
    src/metrics_json.cpp
    src/slim.cpp
    src/sparse_cholesky.cpp
    src/symmetric_dirichlet.cpp
    src/symmetric_permutation.cpp
    src/tutte.cpp
    src/untangle.cpp
    src/uv_map.cpp
  PUBLIC_DEPS unfurl_segment
  PRIVATE_DEPS unfurl_cholmod Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json)
