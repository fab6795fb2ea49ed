#pragma once
// Helpers of the slice source tests: analytic voxel patterns, TIFF writing with libtiff, byte
// encodings (endianness, gzip, zlib) and a voxel-for-voxel comparison of a source with its data.

#include <gtest/gtest.h>
#include <tiffio.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "slice_source.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::test {

// The names every slice source test uses (they say `using namespace unfurl::test;`).
namespace fs = std::filesystem;
using unfurl::Status;
using volume::detail::openMetaImageSource, volume::detail::openNrrdSource, volume::detail::openSliceSource,
    volume::detail::openTiffSource;

/// 65535 at the origin, then falling in steps of 97: covers values >= 2^15 and the full range.
inline std::uint16_t pattern16(int x, int y, int z) {
  return std::uint16_t(65535 - ((x * 7 + y * 13 + z * 31) * 97) % 65536);
}
inline std::int16_t patternS16(int x, int y, int z) { return std::int16_t(int(pattern16(x, y, z)) - 32768); }
inline std::uint8_t pattern8(int x, int y, int z) { return std::uint8_t(255 - (x * 7 + y * 13 + z * 31) % 256); }
inline std::int8_t patternS8(int x, int y, int z) { return std::int8_t(int(pattern8(x, y, z)) - 128); }
inline float patternF(int x, int y, int z) { return 0.001f * float(x * 7 + y * 13) - 250.5f * float(z) + 1e-7f; }

/// A width × height × depth volume of f(x, y, z), x fastest.
template <typename T, typename F>
std::vector<T> makeVolume(int width, int height, int depth, F f) {
  std::vector<T> v;
  v.reserve(std::size_t(width) * std::size_t(height) * std::size_t(depth));
  for (int z = 0; z < depth; ++z)
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) v.push_back(static_cast<T>(f(x, y, z)));
  return v;
}

/// The bytes of `values` in little- or big-endian order.
template <typename T>
std::string bytesOf(const T* values, std::size_t count, bool bigEndian) {
  std::string bytes(count * sizeof(T), '\0');
  std::memcpy(bytes.data(), values, bytes.size());
  if (bigEndian != (std::endian::native == std::endian::big) && sizeof(T) > 1) {
    for (std::size_t i = 0; i < count; ++i)
      std::reverse(bytes.begin() + std::ptrdiff_t(i * sizeof(T)), bytes.begin() + std::ptrdiff_t((i + 1) * sizeof(T)));
  }
  return bytes;
}
template <typename T>
std::string bytesOf(const std::vector<T>& values, bool bigEndian) {
  return bytesOf(values.data(), values.size(), bigEndian);
}

/// A gzip stream (windowBits 15 + 16) or a zlib stream (15) of `data`.
inline std::string deflateBytes(std::string_view data, bool gzip) {
  z_stream s{};
  EXPECT_EQ(deflateInit2(&s, 6, Z_DEFLATED, gzip ? 15 + 16 : 15, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&s, uLong(data.size())) + 64, '\0');
  s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  s.avail_in = uInt(data.size());
  s.next_out = reinterpret_cast<Bytef*>(out.data());
  s.avail_out = uInt(out.size());
  EXPECT_EQ(deflate(&s, Z_FINISH), Z_STREAM_END);
  out.resize(s.total_out);
  deflateEnd(&s);
  return out;
}
inline std::string gzipBytes(std::string_view data) { return deflateBytes(data, true); }
inline std::string zlibBytes(std::string_view data) { return deflateBytes(data, false); }

// --- TIFF writing ----------------------------------------------------------------------------------

struct TiffLayout {
  std::uint16_t compression = COMPRESSION_NONE;
  std::uint16_t predictor = 0;                  ///< 0: none written
  std::uint32_t rowsPerStrip = 0;               ///< 0: one strip
  std::uint32_t tileWidth = 0, tileHeight = 0;  ///< both > 0: tiled
  std::uint16_t samplesPerPixel = 1;            ///< 3 writes RGB (the same value in each channel)
  bool palette = false;                         ///< 8-bit colour-mapped (a grey ramp colormap)
};

template <typename T>
constexpr std::uint16_t tiffSampleFormat() {
  if constexpr (std::is_floating_point_v<T>) return SAMPLEFORMAT_IEEEFP;
  if constexpr (std::is_signed_v<T>) return SAMPLEFORMAT_INT;
  return SAMPLEFORMAT_UINT;
}

/// Writes one image (the current directory) of width × height values.
template <typename T>
void writeTiffImage(TIFF* tiff, const T* values, std::uint32_t width, std::uint32_t height, const TiffLayout& layout) {
  const std::uint16_t spp = layout.samplesPerPixel;
  ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, width));
  ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, height));
  ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, std::uint16_t(8 * sizeof(T))));
  ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, spp));
  ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_SAMPLEFORMAT, tiffSampleFormat<T>()));
  ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC,
                           layout.palette ? PHOTOMETRIC_PALETTE
                           : spp == 3     ? PHOTOMETRIC_RGB
                                          : PHOTOMETRIC_MINISBLACK));
  if (layout.palette) {
    std::vector<std::uint16_t> ramp(std::size_t(1) << (8 * sizeof(T)));
    for (std::size_t i = 0; i < ramp.size(); ++i) ramp[i] = std::uint16_t(i * 257);
    ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_COLORMAP, ramp.data(), ramp.data(), ramp.data()));
  }
  ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG));
  ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_COMPRESSION, layout.compression));
  if (layout.predictor) {
    ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_PREDICTOR, layout.predictor));
  }
  const auto pixel = [&](std::uint32_t x, std::uint32_t y) { return values[std::size_t(y) * width + x]; };
  if (layout.tileWidth > 0) {
    ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_TILEWIDTH, layout.tileWidth));
    ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_TILELENGTH, layout.tileHeight));
    std::vector<T> tile(std::size_t(layout.tileWidth) * layout.tileHeight * spp);
    for (std::uint32_t y0 = 0; y0 < height; y0 += layout.tileHeight) {
      for (std::uint32_t x0 = 0; x0 < width; x0 += layout.tileWidth) {
        std::fill(tile.begin(), tile.end(), T(0));
        for (std::uint32_t y = y0; y < std::min(height, y0 + layout.tileHeight); ++y)
          for (std::uint32_t x = x0; x < std::min(width, x0 + layout.tileWidth); ++x)
            for (std::uint16_t c = 0; c < spp; ++c)
              tile[(std::size_t(y - y0) * layout.tileWidth + (x - x0)) * spp + c] = pixel(x, y);
        const tmsize_t size = tmsize_t(tile.size() * sizeof(T));
        ASSERT_EQ(TIFFWriteEncodedTile(tiff, TIFFComputeTile(tiff, x0, y0, 0, 0), tile.data(), size), size);
      }
    }
  } else {
    const std::uint32_t rowsPerStrip = layout.rowsPerStrip ? layout.rowsPerStrip : height;
    ASSERT_TRUE(TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, rowsPerStrip));
    for (std::uint32_t y0 = 0; y0 < height; y0 += rowsPerStrip) {
      const std::uint32_t rows = std::min(rowsPerStrip, height - y0);
      std::vector<T> strip;  // a copy: libtiff's predictors modify the buffer
      for (std::uint32_t y = y0; y < y0 + rows; ++y)
        for (std::uint32_t x = 0; x < width; ++x)
          for (std::uint16_t c = 0; c < spp; ++c) strip.push_back(pixel(x, y));
      const tmsize_t size = tmsize_t(strip.size() * sizeof(T));
      ASSERT_EQ(TIFFWriteEncodedStrip(tiff, TIFFComputeStrip(tiff, y0, 0), strip.data(), size), size);
    }
  }
}

/// Writes `pages` images of width × height values each (pages == 1: a single-page TIFF).
template <typename T>
void writeTiff(const std::filesystem::path& path, const T* values, std::uint32_t width, std::uint32_t height,
               const TiffLayout& layout = {}, std::uint32_t pages = 1) {
  TIFF* tiff = TIFFOpen(path.c_str(), "w");
  ASSERT_NE(tiff, nullptr) << path;
  for (std::uint32_t p = 0; p < pages; ++p) {
    writeTiffImage(tiff, values + std::size_t(p) * width * height, width, height, layout);
    ASSERT_TRUE(TIFFWriteDirectory(tiff));
  }
  TIFFClose(tiff);
}

/// Writes a folder of single-page slices named by `name(z)` from a width × height × depth volume.
template <typename T, typename Name>
void writeTiffFolder(const std::filesystem::path& folder, const std::vector<T>& volume, int width, int height,
                     int depth, Name name, const TiffLayout& layout = {}) {
  std::filesystem::create_directories(folder);
  for (int z = 0; z < depth; ++z) {
    writeTiff(folder / name(z), volume.data() + std::size_t(z) * std::size_t(width) * std::size_t(height),
              std::uint32_t(width), std::uint32_t(height), layout);
  }
}

/// "00012.tif".
inline std::string sliceName(int z) {
  char name[32];
  std::snprintf(name, sizeof(name), "%05d.tif", z);
  return name;
}

// --- comparison --------------------------------------------------------------------------------------

/// Reads every slice and expects it to equal float(volume value), voxel for voxel.
template <typename T>
void expectVoxelForVoxel(volume::detail::SliceSource& source, const std::vector<T>& volume) {
  const auto& info = source.info();
  const std::size_t slice = std::size_t(info.width) * std::size_t(info.height);
  ASSERT_EQ(slice * std::size_t(info.depth), volume.size());
  std::vector<float> out(slice);
  std::size_t mismatches = 0;
  for (int z = 0; z < info.depth; ++z) {
    std::fill(out.begin(), out.end(), -12345.0f);
    source.readSlice(z, out.data());
    for (std::size_t i = 0; i < slice; ++i) {
      const float expected = static_cast<float>(volume[std::size_t(z) * slice + i]);
      if (!(out[i] == expected) && mismatches++ < 5) {
        ADD_FAILURE() << "voxel (" << i % std::size_t(info.width) << ", " << i / std::size_t(info.width) << ", " << z
                      << "): read " << out[i] << ", expected " << expected;
      }
    }
  }
  EXPECT_EQ(mismatches, 0u);
}

/// Reads every slice in order and returns the message of the Error with `status` that must stop it
/// ("" and a failure when none does).
inline std::string errorReadingEverySlice(volume::detail::SliceSource& source, Status status) {
  std::vector<float> out(std::size_t(source.info().width) * std::size_t(source.info().height));
  return errorOf(
      [&] {
        for (int z = 0; z < source.info().depth; ++z) source.readSlice(z, out.data());
      },
      status);
}

/// True when `text` contains `part`.
inline bool contains(std::string_view text, std::string_view part) { return text.find(part) != std::string_view::npos; }

/// The header fields a reader reports for a width × height × depth file of `dtype` with a voxel size
/// of `voxelSizeUm` and nothing to warn about.
inline void expectCleanInfo(const volume::detail::SliceSourceInfo& info, const std::string& format,
                            const std::string& dtype, int width, int height, int depth, double voxelSizeUm) {
  EXPECT_EQ(info.format, format);
  EXPECT_EQ(info.dtype, dtype);
  EXPECT_EQ(info.width, width);
  EXPECT_EQ(info.height, height);
  EXPECT_EQ(info.depth, depth);
  ASSERT_TRUE(info.voxelSizeUm.has_value());
  EXPECT_DOUBLE_EQ(*info.voxelSizeUm, voxelSizeUm);
  EXPECT_TRUE(info.warnings.empty());
}

}  // namespace unfurl::test
