#include "unfurl/texture/dependency_info.hpp"

#include <OpenEXR/OpenEXRConfig.h>

#include <string>

#include "embree_scene.hpp"

namespace unfurl::texture {

std::vector<DependencyVersion> dependencyVersions() {
  return {{"Embree", embree::version()}, {"OpenEXR", OPENEXR_VERSION_STRING}};
}

}  // namespace unfurl::texture
