#pragma once
#include <string>

namespace unfurl {
/// "major.minor.patch" of this build.
const char* versionString() noexcept;
}  // namespace unfurl
