#pragma once
#include "unfurl/core/dependency_info.hpp"

namespace unfurl::texture {
/// Embree (from a device created and released for the query) and OpenEXR.
std::vector<DependencyVersion> dependencyVersions();
}  // namespace unfurl::texture
