#pragma once
// TIFF files written with libtiff directly, for the readers' tests (header only: include it from
// tests that link libtiff).
#include <gtest/gtest.h>
#include <tiffio.h>

#include <cstdint>
#include <filesystem>
#include <vector>

namespace unfurl::test {

/// A one-channel TIFF whose header declares width × height samples of `bitsPerSample` in one strip
/// of `compression` while the strip holds only `stripBytes` zero bytes: a file that lies about its
/// size. `sampleFormat` 0 leaves the tag out (libtiff's default, unsigned).
inline void writeOneStripTiff(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
                              std::uint16_t bitsPerSample, std::uint16_t sampleFormat, std::uint16_t compression,
                              std::size_t stripBytes) {
  TIFF* tiff = TIFFOpen(path.c_str(), "w");
  ASSERT_NE(tiff, nullptr) << path;
  TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, width);
  TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, height);
  TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, bitsPerSample);
  TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, std::uint16_t(1));
  if (sampleFormat != 0) TIFFSetField(tiff, TIFFTAG_SAMPLEFORMAT, sampleFormat);
  TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
  TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, height);
  TIFFSetField(tiff, TIFFTAG_COMPRESSION, compression);
  std::vector<char> raw(stripBytes);
  ASSERT_EQ(TIFFWriteRawStrip(tiff, 0, raw.data(), tmsize_t(raw.size())), tmsize_t(raw.size()));
  TIFFClose(tiff);
}

}  // namespace unfurl::test
