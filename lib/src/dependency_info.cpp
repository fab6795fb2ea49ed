#include "unfurl/core/dependency_info.hpp"

#include <png.h>
#include <tbb/version.h>

namespace unfurl {

std::vector<DependencyVersion> coreDependencyVersions() {
  return {{"oneTBB", TBB_runtime_version()}, {"libpng", png_get_libpng_ver(nullptr)}};
}

}  // namespace unfurl
