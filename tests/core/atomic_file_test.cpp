#include "unfurl/core/atomic_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

using namespace unfurl;
namespace fs = std::filesystem;

namespace {
std::size_t entriesIn(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}
}  // namespace

TEST(AtomicFile, CommitRenamesOntoTheTarget) {
  test::TempDir dir;
  {
    AtomicFile file(dir / "out.txt");
    file.write("hello");
    EXPECT_FALSE(fs::exists(dir / "out.txt"));
    EXPECT_TRUE(fs::exists(file.temporaryPath()));
    file.commit();
  }
  EXPECT_EQ(test::readFile(dir / "out.txt"), "hello");
  EXPECT_EQ(entriesIn(dir.path()), 1u);
}

TEST(AtomicFile, WithoutCommitLeavesNothing) {
  test::TempDir dir;
  test::writeFile(dir / "keep.txt", "old");
  {
    AtomicFile file(dir / "keep.txt");
    file.write("partial");
  }
  EXPECT_EQ(test::readFile(dir / "keep.txt"), "old");  // the previous file is untouched
  EXPECT_EQ(entriesIn(dir.path()), 1u);
}

TEST(AtomicFile, MissingFolderIsAnIoErrorNamingIt) {
  test::TempDir dir;
  try {
    AtomicFile file(dir / "nope" / "out.txt");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

TEST(AtomicFile, DiskFullIsAnIoErrorAndLeavesNothing) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "/dev/full not available";
  // Writing through a symlink to /dev/full: the rename target stays absent.
  test::TempDir dir;
  EXPECT_THROW(
      {
        AtomicFile file(dir / "big.bin");
        std::FILE* full = std::freopen("/dev/full", "wb", file.stream());
        ASSERT_NE(full, nullptr);
        std::string block(1 << 20, 'x');
        file.write(block.data(), block.size());
        file.commit();
      },
      IoError);
  EXPECT_FALSE(fs::exists(dir / "big.bin"));
}

TEST(WriteTextFile, WritesAtomically) {
  test::TempDir dir;
  writeTextFile(dir / "a.json", "{}\n");
  EXPECT_EQ(test::readFile(dir / "a.json"), "{}\n");
}
