#include "unfurl/volume/dependency_info.hpp"

#include <openvdb/openvdb.h>

#include <string>

namespace unfurl::volume {

std::vector<DependencyVersion> dependencyVersions() {
  openvdb::initialize();  // idempotent; registers grid types
  return {{"OpenVDB",
           std::string(openvdb::getLibraryVersionString()) + " (ABI " + openvdb::getLibraryAbiVersionString() + ")"}};
}

}  // namespace unfurl::volume
