#pragma once
// Versions of the third-party libraries a module is linked against, queried at run time from the
// libraries themselves (so a mismatch between headers and the installed library shows).

#include <string>
#include <vector>

namespace unfurl {

struct DependencyVersion {
  std::string name;     ///< "oneTBB", "libtiff", ...
  std::string version;  ///< as the library reports it
};

/// Libraries used by the core module (oneTBB, libpng).
std::vector<DependencyVersion> coreDependencyVersions();

}  // namespace unfurl
