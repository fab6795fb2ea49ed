#include <gtest/gtest.h>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/image.hpp"

using namespace unfurl;

TEST(ImagePng, EightBitRgbRoundTripsExactly) {
  test::TempDir dir;
  Image8 image(7, 5, 3);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x)
      for (int c = 0; c < 3; ++c) image.at(x, y, c) = std::uint8_t(x * 31 + y * 17 + c * 5);
  writePng(dir / "a.png", image, {{"unfurl:range", "0 1"}});
  const Image8 back = readPng8(dir / "a.png");
  ASSERT_EQ(back.width(), 7);
  ASSERT_EQ(back.height(), 5);
  ASSERT_EQ(back.channels(), 3);
  EXPECT_TRUE(std::equal(image.data(), image.data() + image.size(), back.data()));
}

TEST(ImagePng, SixteenBitGreyRoundTripsExactly) {
  test::TempDir dir;
  Image16 image(300, 2, 1);
  for (int x = 0; x < 300; ++x) {
    image.at(x, 0) = std::uint16_t(x * 218);
    image.at(x, 1) = std::uint16_t(65535 - x);
  }
  writePng(dir / "b.png", image);
  const Image16 back = readPng16(dir / "b.png");
  ASSERT_EQ(back.channels(), 1);
  EXPECT_TRUE(std::equal(image.data(), image.data() + image.size(), back.data()));
}

TEST(ImagePng, RejectsEmptyImagesAndBadFiles) {
  test::TempDir dir;
  EXPECT_THROW(writePng(dir / "e.png", Image8()), InvalidInputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "e.png"));
  test::writeFile(dir / "not.png", "GIF89a garbage");
  EXPECT_THROW(readPng8(dir / "not.png"), InvalidInputError);
  std::string truncated = test::readFile([&] {
    writePng(dir / "ok.png", Image8(64, 64, 1, 7));
    return dir / "ok.png";
  }());
  truncated.resize(truncated.size() / 2);
  test::writeFile(dir / "half.png", truncated);
  EXPECT_THROW(readPng8(dir / "half.png"), InvalidInputError);
  EXPECT_THROW(readPng8(dir / "missing.png"), IoError);
}
