unfurl_module(NAME unfurl_flatten
  SOURCES
    src/dependency_info.cpp
  PUBLIC_DEPS unfurl_segment
  PRIVATE_DEPS unfurl_cholmod Eigen3::Eigen TBB::tbb)
