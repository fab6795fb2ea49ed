#include "huge_pages.hpp"

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include "unfurl/core/huge_pages.hpp"

namespace unfurl::cli {
namespace {

constexpr const char* kTunable = "glibc.malloc.hugetlb=1";

// A sanitizer's allocator replaces glibc's: the tunable would change nothing.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizerAllocator = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitizerAllocator = true;
#else
constexpr bool kSanitizerAllocator = false;
#endif
#else
constexpr bool kSanitizerAllocator = false;
#endif

bool tunableSet() {
  const char* t = std::getenv("GLIBC_TUNABLES");
  return t && std::strstr(t, "glibc.malloc.hugetlb") != nullptr;
}

}  // namespace

void useHugePagesForLargeAllocations(char** argv) {
  if (kSanitizerAllocator || tunableSet() || !unfurl::hugePageAdviceApplies()) return;
  const char* old = std::getenv("GLIBC_TUNABLES");
  const std::string previous = old ? old : "";
  const std::string tunables = previous.empty() ? kTunable : previous + ":" + kTunable;
  if (setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
  // Still here: the re-execution failed; go on with normal pages and the environment as it was.
  if (old) {
    setenv("GLIBC_TUNABLES", previous.c_str(), 1);
  } else {
    unsetenv("GLIBC_TUNABLES");
  }
}

std::string largeAllocationPages() {
  if (kSanitizerAllocator) return "the sanitizer's allocator";
  if (tunableSet()) return std::string("transparent huge pages (GLIBC_TUNABLES=") + std::getenv("GLIBC_TUNABLES") + ")";
  const std::string& mode = unfurl::transparentHugePageMode();
  if (mode == "always") return "transparent huge pages (the kernel's mode is always)";
  if (unfurl::hugePagesOptedOut()) return "4 KiB pages (UNFURL_HUGE_PAGES=0)";
  if (mode.empty()) return "4 KiB pages (no transparent huge pages on this system)";
  return "4 KiB pages (the kernel's transparent huge page mode is " + mode + ")";
}

}  // namespace unfurl::cli
