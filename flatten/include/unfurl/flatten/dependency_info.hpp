#pragma once
#include "unfurl/core/dependency_info.hpp"

namespace unfurl::flatten {
/// CHOLMOD (SuiteSparse) and Eigen.
std::vector<DependencyVersion> dependencyVersions();
}  // namespace unfurl::flatten
