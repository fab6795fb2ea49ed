#include "unfurl/flatten/dependency_info.hpp"

#include <cholmod.h>

#include <Eigen/Core>
#include <string>

namespace unfurl::flatten {

std::vector<DependencyVersion> dependencyVersions() {
  int v[3] = {0, 0, 0};
  cholmod_version(v);
  return {{"CHOLMOD", std::to_string(v[0]) + "." + std::to_string(v[1]) + "." + std::to_string(v[2])},
          {"Eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                        std::to_string(EIGEN_MINOR_VERSION)}};
}

}  // namespace unfurl::flatten
