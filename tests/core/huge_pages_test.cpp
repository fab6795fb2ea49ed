#include "unfurl/core/huge_pages.hpp"

#include <gtest/gtest.h>
#include <sys/mman.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "test_support.hpp"

namespace {

using unfurl::adviseHugePages;
using unfurl::hugePageAdviceApplies;
using unfurl::test::advisedForHugePages;
using unfurl::test::vmFlagsAt;

constexpr std::size_t kMiB = std::size_t(1) << 20;

/// A fresh anonymous mapping of its own (not shared with other blocks, unlike malloc's), unmapped
/// by the holder.
struct Block {
  explicit Block(std::size_t bytes) : size(bytes) {
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    data = p == MAP_FAILED ? nullptr : static_cast<char*>(p);
  }
  ~Block() {
    if (data) munmap(data, size);
  }
  Block(const Block&) = delete;
  Block& operator=(const Block&) = delete;
  char* get() const { return data; }
  explicit operator bool() const { return data != nullptr; }
  char* data = nullptr;
  std::size_t size = 0;
};

/// The first 2 MiB boundary inside p.
const char* firstWholePage(const char* p) {
  const std::uintptr_t a = (reinterpret_cast<std::uintptr_t>(p) + 2 * kMiB - 1) & ~(2 * kMiB - 1);
  return reinterpret_cast<const char*>(a);
}

bool skipUnlessMadviseMode() {
  if (unfurl::transparentHugePageMode() == "madvise") return false;
  std::printf(
      "[ skipped part ] the kernel's transparent huge page mode is \"%s\", not madvise: the advice does nothing\n",
      unfurl::transparentHugePageMode().c_str());
  return true;
}

TEST(HugePages, ModeIsTheBracketedWordOfTheKernelsSetting) {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  if (!std::getline(in, line)) {
    EXPECT_EQ(unfurl::transparentHugePageMode(), "");
    return;
  }
  EXPECT_NE(line.find("[" + unfurl::transparentHugePageMode() + "]"), std::string::npos) << line;
}

TEST(HugePages, AdviceMarksTheWholeHugePagesOfALargeBlock) {
  if (skipUnlessMadviseMode()) return;
  ASSERT_TRUE(hugePageAdviceApplies()) << "UNFURL_HUGE_PAGES is set to 0 in the test's environment";
  const Block b(16 * kMiB);
  ASSERT_TRUE(b);
  EXPECT_FALSE(advisedForHugePages(firstWholePage(b.get())));
  adviseHugePages(b.get(), 16 * kMiB);
  EXPECT_TRUE(advisedForHugePages(firstWholePage(b.get()))) << vmFlagsAt(firstWholePage(b.get()));
  EXPECT_TRUE(advisedForHugePages(firstWholePage(b.get()) + 12 * kMiB));
  b.get()[0] = 1;  // still ordinary memory
}

TEST(HugePages, SmallBlocksAndNullAreLeftAlone) {
  if (skipUnlessMadviseMode()) return;
  const Block b(3 * kMiB);  // under kHugePageAdviceMinBytes
  ASSERT_TRUE(b);
  adviseHugePages(b.get(), 3 * kMiB);
  EXPECT_FALSE(advisedForHugePages(b.get() + kMiB)) << vmFlagsAt(b.get() + kMiB);
  adviseHugePages(nullptr, 64 * kMiB);  // no effect, no crash
}

TEST(HugePages, EnvironmentZeroTurnsTheAdviceOff) {
  if (skipUnlessMadviseMode()) return;
  const char* old = std::getenv("UNFURL_HUGE_PAGES");
  const std::string previous = old ? old : "";
  setenv("UNFURL_HUGE_PAGES", "0", 1);
  EXPECT_FALSE(hugePageAdviceApplies());
  const Block b(16 * kMiB);
  ASSERT_TRUE(b);
  adviseHugePages(b.get(), 16 * kMiB);
  EXPECT_FALSE(advisedForHugePages(firstWholePage(b.get())));
  setenv("UNFURL_HUGE_PAGES", "1", 1);
  EXPECT_TRUE(hugePageAdviceApplies());
  if (old) {
    setenv("UNFURL_HUGE_PAGES", previous.c_str(), 1);
  } else {
    unsetenv("UNFURL_HUGE_PAGES");
  }
}

}  // namespace
