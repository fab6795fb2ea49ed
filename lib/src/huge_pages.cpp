#include "unfurl/core/huge_pages.hpp"

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace unfurl {

const std::string& transparentHugePageMode() {
  static const std::string mode = [] {
    std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string line;
    if (!std::getline(in, line)) return std::string();
    const std::size_t open = line.find('['), close = line.find(']');
    if (open == std::string::npos || close == std::string::npos || close < open) return std::string();
    return line.substr(open + 1, close - open - 1);
  }();
  return mode;
}

bool hugePagesOptedOut() {
  const char* v = std::getenv("UNFURL_HUGE_PAGES");
  return v && std::strcmp(v, "0") == 0;
}

bool hugePageAdviceApplies() { return !hugePagesOptedOut() && transparentHugePageMode() == "madvise"; }

void adviseHugePages(void* data, std::size_t bytes) noexcept {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  if (!data || bytes < kHugePageAdviceMinBytes) return;
  try {
    if (!hugePageAdviceApplies()) return;
  } catch (...) {
    return;  // reading the mode failed to allocate: no advice
  }
  constexpr std::uintptr_t kPage = std::uintptr_t(2) << 20;
  const std::uintptr_t begin = (reinterpret_cast<std::uintptr_t>(data) + kPage - 1) & ~(kPage - 1);
  const std::uintptr_t end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kPage - 1);
  if (end > begin) (void)madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

}  // namespace unfurl
