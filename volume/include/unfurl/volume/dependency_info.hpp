#pragma once
#include "unfurl/core/dependency_info.hpp"

namespace unfurl::volume {
/// OpenVDB (library version and ABI, after openvdb::initialize()).
std::vector<DependencyVersion> dependencyVersions();
}  // namespace unfurl::volume
