#include "unfurl/core/version.hpp"

namespace unfurl {
const char* versionString() noexcept { return UNFURL_VERSION_STRING; }
}  // namespace unfurl
