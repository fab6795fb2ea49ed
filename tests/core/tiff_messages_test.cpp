// The libtiff opener with message capture, and the check that a TIFF's strips can hold the image
// its header declares (what lets a reader refuse a huge declared image before allocating it).

#include "unfurl/core/tiff_messages.hpp"

#include <gtest/gtest.h>
#include <tiffio.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using namespace unfurl;

/// A width × height uint8 image in strips of `rowsPerStrip` rows; only the first `stripsWritten`
/// strips get data (-1: all), each encoded with `compression` from a constant value.
void writeTiff(const fs::path& path, std::uint32_t width, std::uint32_t height, std::uint16_t compression,
               std::uint32_t rowsPerStrip, int stripsWritten = -1) {
  TIFF* tiff = TIFFOpen(path.c_str(), "w");
  ASSERT_NE(tiff, nullptr);
  TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, width);
  TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, height);
  TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, std::uint16_t(8));
  TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, std::uint16_t(1));
  TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
  TIFFSetField(tiff, TIFFTAG_COMPRESSION, compression);
  TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, rowsPerStrip);
  const std::uint32_t strips = (height + rowsPerStrip - 1) / rowsPerStrip;
  std::vector<std::uint8_t> strip(std::size_t(width) * rowsPerStrip, 7);
  for (std::uint32_t s = 0; s < strips && (stripsWritten < 0 || int(s) < stripsWritten); ++s) {
    const std::uint32_t rows = std::min(rowsPerStrip, height - s * rowsPerStrip);
    ASSERT_GT(TIFFWriteEncodedStrip(tiff, s, strip.data(), tmsize_t(std::size_t(rows) * width)), 0);
  }
  TIFFClose(tiff);
}

/// tiffStorageProblem() of the file for width × height uint8 pixels.
std::string problemOf(const fs::path& path, std::uint64_t decodedBytes) {
  TiffMessages messages;
  TIFF* tiff = openTiffCapturing(path, "r", &messages);
  EXPECT_NE(tiff, nullptr) << messages.reason();
  if (!tiff) return "cannot open";
  const std::string problem = tiffStorageProblem(tiff, fs::file_size(path), decodedBytes);
  TIFFClose(tiff);
  return problem;
}

TEST(TiffStorage, CompleteImagesArePlausibleWithEveryCodec) {
  test::TempDir dir;
  for (const std::uint16_t compression :
       {COMPRESSION_NONE, COMPRESSION_PACKBITS, COMPRESSION_LZW, COMPRESSION_ADOBE_DEFLATE}) {
    SCOPED_TRACE(compression);
    // 1000 x 1000 of one value: Deflate and LZW compress it close to their limits.
    writeTiff(dir / "t.tif", 1000, 1000, compression, 250);
    EXPECT_EQ(problemOf(dir / "t.tif", 1000 * 1000), "");
  }
}

TEST(TiffStorage, UncompressedStripsMustHoldEveryByte) {
  test::TempDir dir;
  writeTiff(dir / "t.tif", 1000, 1000, COMPRESSION_NONE, 100, 3);  // 3 of 10 strips written
  const std::string problem = problemOf(dir / "t.tif", 1000 * 1000);
  EXPECT_NE(problem.find("the strips hold 300000 bytes, too few for 1000000 bytes of uncompressed data"),
            std::string::npos)
      << problem;
}

TEST(TiffStorage, CompressedStripsAreBoundedByTheCodecsLargestRatio) {
  test::TempDir dir;
  // One Deflate strip of 1000 constant rows is about 1 KB: it cannot decode to 100 MB.
  writeTiff(dir / "t.tif", 1000, 1000, COMPRESSION_ADOBE_DEFLATE, 1000);
  EXPECT_EQ(problemOf(dir / "t.tif", 1000 * 1000), "");
  const std::string problem = problemOf(dir / "t.tif", std::uint64_t(100) << 20);
  EXPECT_NE(problem.find("too few for 104857600 bytes of Deflate data"), std::string::npos) << problem;
}

TEST(TiffStorage, ACompressionSchemeLibtiffCannotDecodeIsNamed) {
  // Without a ratio bound a short file could declare any size: a scheme libtiff cannot decode
  // would fail only after the image's buffers were allocated.
  test::TempDir dir;
  writeTiff(dir / "t.tif", 100, 100, COMPRESSION_NONE, 100);
  std::string bytes = test::readFile(dir / "t.tif");
  std::uint32_t ifd = 0;
  std::memcpy(&ifd, bytes.data() + 4, 4);
  std::uint16_t entries = 0;
  std::memcpy(&entries, bytes.data() + ifd, 2);
  bool patched = false;
  for (std::uint16_t i = 0; i < entries; ++i) {
    char* entry = bytes.data() + ifd + 2 + 12 * i;
    std::uint16_t tag = 0;
    std::memcpy(&tag, entry, 2);
    if (tag != TIFFTAG_COMPRESSION) continue;
    const std::uint16_t unknown = 65528;
    std::memcpy(entry + 8, &unknown, 2);
    patched = true;
  }
  ASSERT_TRUE(patched);
  test::writeFile(dir / "t.tif", bytes);
  EXPECT_EQ(problemOf(dir / "t.tif", 100 * 100), "compression scheme 65528 is not one this libtiff decodes");
}

TEST(TiffStorage, AStripPastTheEndOfTheFileIsNamed) {
  test::TempDir dir;
  writeTiff(dir / "t.tif", 100, 100, COMPRESSION_NONE, 100);
  const std::string bytes = test::readFile(dir / "t.tif");
  TiffMessages messages;
  TIFF* tiff = openTiffCapturing(dir / "t.tif", "r", &messages);
  ASSERT_NE(tiff, nullptr);
  // As if the file had been cut after the header: the strip's bytes lie beyond its end (libtiff
  // may present one big uncompressed strip as several, hence no byte count here).
  const std::string problem = tiffStorageProblem(tiff, 100, 100 * 100);
  TIFFClose(tiff);
  EXPECT_EQ(problem.rfind("strip 0 (", 0), 0u) << problem;
  EXPECT_NE(problem.find("lies past the end of the file (100 bytes)"), std::string::npos) << problem;
  EXPECT_GT(bytes.size(), 100u);
}

}  // namespace
