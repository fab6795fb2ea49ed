unfurl_module(NAME unfurl_merge
  SOURCES
    src/alignment.cpp
    src/composite.cpp
    src/merge.cpp
    src/seam_metrics.cpp
    src/seam_report.cpp
  PUBLIC_DEPS unfurl_texture unfurl_flatten unfurl_volume unfurl_segment
  PRIVATE_DEPS TBB::tbb Eigen3::Eigen nlohmann_json::nlohmann_json)
