// Tiled TIFF writer and a small TIFF reader. libtiff's messages go to handlers attached to each
// handle (TIFFOpenExt, libtiff ≥ 4.5) and end up in the exception message; nothing process-wide
// is changed.

#include <tiffio.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <vector>

#include "tiled_output.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/tiff_messages.hpp"
#include "unfurl/core/tiled_image.hpp"

namespace unfurl {
namespace {

namespace fs = std::filesystem;

std::size_t sampleBytes(TileSampleType type) {
  switch (type) {
    case TileSampleType::UInt8: return 1;
    case TileSampleType::UInt16: return 2;
    case TileSampleType::Float16: return 2;
    case TileSampleType::Float32: return 4;
  }
  return 1;
}

std::string describe(const ImageMetadata& metadata) {
  nlohmann::json object = nlohmann::json::object();
  for (const auto& [key, value] : metadata.values) object[key] = value;
  if (!metadata.description.empty()) object["description"] = metadata.description;
  return object.dump();
}

}  // namespace

bool tiffNeedsBigTiff(std::int64_t width, std::int64_t height, const TiledTiffOptions& options) noexcept {
  if (width < 1 || height < 1 || options.tileSize < 1) return false;
  const std::int64_t t = options.tileSize;
  const double tiles = double((width + t - 1) / t) * double((height + t - 1) / t);
  const double raw = tiles * double(t * t) * double(sampleBytes(options.sampleType));
  // Worst-case codec expansion: LZW codes reach 12 bits for 8-bit input (1.5x); Deflate stored
  // blocks add 5 bytes per 64 KB plus the zlib header.
  const double expansion = options.compression == TiffCompression::Lzw       ? 1.5
                           : options.compression == TiffCompression::Deflate ? 1.001
                                                                             : 1.0;
  const double estimate = raw * expansion + tiles * 64.0 + double(1 << 20);
  return estimate >= 4294967296.0;
}

struct TiledTiffWriter::Impl {
  Impl(fs::path target, std::int64_t w, std::int64_t h, TiledTiffOptions o)
      : options(std::move(o)),
        width(w),
        height(h),
        output(std::move(target)),
        tracker(int((w + options.tileSize - 1) / options.tileSize),
                int((h + options.tileSize - 1) / options.tileSize)) {}
  ~Impl() {
    if (tiff) TIFFClose(tiff);
  }
  const fs::path& path() const { return output.target(); }
  [[noreturn]] void fail(const std::string& what) {
    if (tiff) TIFFClose(tiff);
    tiff = nullptr;
    output.discard();
    broken = true;
    throw IoError(fileMessage(path(), what + ": " + messages.reason()));
  }

  TiledTiffOptions options;
  std::int64_t width, height;
  TemporaryOutput output;
  detail::TileTracker tracker;
  TiffMessages messages;
  TIFF* tiff = nullptr;
  bool bigTiff = false;
  bool broken = false;
  std::vector<unsigned char> tile;  // the one tile held: padded, and modified in place by the predictor
};

TiledTiffWriter::TiledTiffWriter(fs::path path, std::int64_t width, std::int64_t height, TiledTiffOptions options) {
  detail::checkTiledLayout(path, width, height, options.tileSize, options.channels);
  if (options.sampleType == TileSampleType::Float16) {
    throw InvalidInputError(fileMessage(path, "TIFF samples are uint8, uint16 or float32, not half"));
  }
  if (options.metadata.values.count("description")) {
    throw InvalidInputError(fileMessage(path, "metadata key 'description' is reserved for the description"));
  }
  m_impl = std::make_unique<Impl>(std::move(path), width, height, std::move(options));
  Impl& s = *m_impl;
  const TiledTiffOptions& o = s.options;
  s.bigTiff = o.forceBigTiff || tiffNeedsBigTiff(width, height, o);
  s.tiff = openTiffCapturing(s.output.path(), s.bigTiff ? "w8" : "w", &s.messages);
  if (!s.tiff) s.fail("cannot create TIFF file");
  const bool isFloat = o.sampleType == TileSampleType::Float32;
  const std::string description = describe(o.metadata);
  const std::string software = detail::softwareName();
  const uint16_t compression = o.compression == TiffCompression::Lzw       ? COMPRESSION_LZW
                               : o.compression == TiffCompression::Deflate ? COMPRESSION_ADOBE_DEFLATE
                                                                           : COMPRESSION_NONE;
  bool ok = TIFFSetField(s.tiff, TIFFTAG_IMAGEWIDTH, uint32_t(width)) &&
            TIFFSetField(s.tiff, TIFFTAG_IMAGELENGTH, uint32_t(height)) &&
            TIFFSetField(s.tiff, TIFFTAG_TILEWIDTH, uint32_t(o.tileSize)) &&
            TIFFSetField(s.tiff, TIFFTAG_TILELENGTH, uint32_t(o.tileSize)) &&
            TIFFSetField(s.tiff, TIFFTAG_SAMPLESPERPIXEL, uint16_t(1)) &&
            TIFFSetField(s.tiff, TIFFTAG_BITSPERSAMPLE, uint16_t(8 * sampleBytes(o.sampleType))) &&
            TIFFSetField(s.tiff, TIFFTAG_SAMPLEFORMAT, uint16_t(isFloat ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT)) &&
            TIFFSetField(s.tiff, TIFFTAG_PHOTOMETRIC, uint16_t(PHOTOMETRIC_MINISBLACK)) &&
            TIFFSetField(s.tiff, TIFFTAG_PLANARCONFIG, uint16_t(PLANARCONFIG_CONTIG)) &&
            TIFFSetField(s.tiff, TIFFTAG_COMPRESSION, compression) &&
            TIFFSetField(s.tiff, TIFFTAG_IMAGEDESCRIPTION, description.c_str()) &&
            TIFFSetField(s.tiff, TIFFTAG_SOFTWARE, software.c_str());
  if (ok && compression != COMPRESSION_NONE) {
    ok = TIFFSetField(s.tiff, TIFFTAG_PREDICTOR, uint16_t(isFloat ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL));
  }
  if (!ok) s.fail("cannot set TIFF tags");
}

TiledTiffWriter::~TiledTiffWriter() = default;

int TiledTiffWriter::tilesX() const noexcept { return m_impl->tracker.tilesX(); }
int TiledTiffWriter::tilesY() const noexcept { return m_impl->tracker.tilesY(); }
bool TiledTiffWriter::bigTiff() const noexcept { return m_impl->bigTiff; }

void TiledTiffWriter::writeTile(int tx, int ty, const void* data, std::size_t rowStride) {
  Impl& s = *m_impl;
  if (s.broken) throw InvalidInputError(fileMessage(s.path(), "the writer failed or was committed"));
  const std::int64_t t = s.options.tileSize;
  if (tx < 0 || ty < 0 || tx >= tilesX() || ty >= tilesY()) s.tracker.mark(s.path(), tx, ty);  // throws
  const std::int64_t x0 = tx * t, y0 = ty * t;
  const std::size_t w = std::size_t(std::min(t, s.width - x0)), h = std::size_t(std::min(t, s.height - y0));
  const std::size_t bytes = sampleBytes(s.options.sampleType);
  if (!data) throw InvalidInputError(fileMessage(s.path(), "tile data is null"));
  if (rowStride < w * bytes) {
    throw InvalidInputError(fileMessage(s.path(), "row stride " + std::to_string(rowStride) + " is shorter than a " +
                                                      std::to_string(w) + " px tile row"));
  }
  s.tracker.mark(s.path(), tx, ty);
  const std::size_t tileRow = std::size_t(t) * bytes;
  s.tile.assign(tileRow * std::size_t(t), 0);  // edge tiles padded with zeros
  const auto* in = static_cast<const unsigned char*>(data);
  for (std::size_t y = 0; y < h; ++y) std::memcpy(s.tile.data() + y * tileRow, in + y * rowStride, w * bytes);
  const uint32_t index = TIFFComputeTile(s.tiff, uint32_t(x0), uint32_t(y0), 0, 0);
  if (TIFFWriteEncodedTile(s.tiff, index, s.tile.data(), tmsize_t(s.tile.size())) < 0) {
    s.fail("cannot write tile (" + std::to_string(tx) + ", " + std::to_string(ty) + ")");
  }
}

void TiledTiffWriter::commit() {
  Impl& s = *m_impl;
  if (s.broken) throw InvalidInputError(fileMessage(s.path(), "the writer failed or was committed"));
  try {
    s.tracker.checkComplete(s.path());
  } catch (...) {
    TIFFClose(s.tiff);
    s.tiff = nullptr;
    s.output.discard();
    s.broken = true;
    throw;
  }
  s.broken = true;
  const int written = TIFFWriteDirectory(s.tiff);
  const int flushed = written ? TIFFFlush(s.tiff) : 0;
  if (!written || !flushed) s.fail("cannot write the TIFF directory");
  TIFFClose(s.tiff);  // the data is flushed: close cannot lose any
  s.tiff = nullptr;
  if (!s.messages.error.empty()) s.fail("libtiff reported an error");
  s.output.commit();
  s.tile = {};
}

// --- reader ---------------------------------------------------------------------------------------

ImageF readTiffAsFloat(const fs::path& path, TiffInfo* info) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(fileMessage(path, "no such file"));
  if (fs::is_directory(path, ec)) throw IoError(fileMessage(path, "is a folder, expected a TIFF file"));
  TiffMessages messages;
  TIFF* tiff = openTiffCapturing(path, "rm", &messages);
  if (!tiff) throw IoError(fileMessage(path, "not a readable TIFF file: " + messages.reason()));
  std::unique_ptr<TIFF, void (*)(TIFF*)> closer(tiff, TIFFClose);

  TiffInfo found;
  uint32_t width = 0, height = 0, tileWidth = 0, tileHeight = 0;
  uint16_t samples = 1, bits = 8, format = SAMPLEFORMAT_UINT, compression = COMPRESSION_NONE, planar = 1;
  TIFFGetField(tiff, TIFFTAG_IMAGEWIDTH, &width);
  TIFFGetField(tiff, TIFFTAG_IMAGELENGTH, &height);
  TIFFGetFieldDefaulted(tiff, TIFFTAG_SAMPLESPERPIXEL, &samples);
  TIFFGetFieldDefaulted(tiff, TIFFTAG_BITSPERSAMPLE, &bits);
  TIFFGetFieldDefaulted(tiff, TIFFTAG_SAMPLEFORMAT, &format);
  TIFFGetFieldDefaulted(tiff, TIFFTAG_COMPRESSION, &compression);
  TIFFGetFieldDefaulted(tiff, TIFFTAG_PLANARCONFIG, &planar);
  const bool tiled = TIFFIsTiled(tiff);
  if (tiled) {
    TIFFGetField(tiff, TIFFTAG_TILEWIDTH, &tileWidth);
    TIFFGetField(tiff, TIFFTAG_TILELENGTH, &tileHeight);
  }
  if (samples != 1) {
    throw InvalidInputError(fileMessage(path, std::to_string(samples) + " samples per pixel, expected 1"));
  }
  if (format == SAMPLEFORMAT_UINT && bits == 8) {
    found.sampleType = TileSampleType::UInt8;
  } else if (format == SAMPLEFORMAT_UINT && bits == 16) {
    found.sampleType = TileSampleType::UInt16;
  } else if (format == SAMPLEFORMAT_IEEEFP && bits == 32) {
    found.sampleType = TileSampleType::Float32;
  } else {
    throw InvalidInputError(fileMessage(path, "unsupported samples: " + std::to_string(bits) + " bit, format " +
                                                  std::to_string(format) + " (expected uint8, uint16 or float32)"));
  }
  if (width == 0 || height == 0) throw InvalidInputError(fileMessage(path, "empty image"));
  if (std::uint64_t(width) * height > (std::uint64_t(1) << 28)) {
    throw OutOfMemoryError(fileMessage(
        path, std::to_string(width) + " x " + std::to_string(height) + " pixels exceed the reader's limit of 2^28"));
  }
  if (tiled && (tileWidth == 0 || tileHeight == 0 || tileWidth > 65536 || tileHeight > 65536)) {
    throw InvalidInputError(fileMessage(path, "bad tile size"));
  }
  found.width = width;
  found.height = height;
  found.tileWidth = int(tileWidth);
  found.tileHeight = int(tileHeight);
  found.compression = compression == COMPRESSION_LZW ? TiffCompression::Lzw
                      : (compression == COMPRESSION_ADOBE_DEFLATE || compression == COMPRESSION_DEFLATE)
                          ? TiffCompression::Deflate
                          : TiffCompression::None;
  found.bigTiff = TIFFIsBigTIFF(tiff);
  char* text = nullptr;
  if (TIFFGetField(tiff, TIFFTAG_SOFTWARE, &text) && text) found.software = text;
  text = nullptr;
  if (TIFFGetField(tiff, TIFFTAG_IMAGEDESCRIPTION, &text) && text) {
    const nlohmann::json object = nlohmann::json::parse(text, nullptr, false);
    if (object.is_object()) {
      for (const auto& [key, value] : object.items()) {
        const std::string v = value.is_string() ? value.get<std::string>() : value.dump();
        if (key == "description") {
          found.metadata.description = v;
        } else {
          found.metadata.values[key] = v;
        }
      }
    } else {
      found.metadata.description = text;
    }
  }

  const std::size_t bytes = sampleBytes(found.sampleType);
  ImageF image(int(width), int(height), 1);
  auto convert = [&](const unsigned char* src, float* dst, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      if (found.sampleType == TileSampleType::UInt8) {
        dst[i] = float(src[i]);
      } else if (found.sampleType == TileSampleType::UInt16) {
        std::uint16_t v;
        std::memcpy(&v, src + 2 * i, 2);
        dst[i] = float(v);
      } else {
        std::memcpy(dst + i, src + 4 * i, 4);
      }
    }
  };
  if (tiled) {
    std::vector<unsigned char> buffer(std::size_t(tileWidth) * tileHeight * bytes);
    for (uint32_t y0 = 0; y0 < height; y0 += tileHeight) {
      for (uint32_t x0 = 0; x0 < width; x0 += tileWidth) {
        const uint32_t index = TIFFComputeTile(tiff, x0, y0, 0, 0);
        if (TIFFReadEncodedTile(tiff, index, buffer.data(), tmsize_t(buffer.size())) < 0) {
          throw InvalidInputError(fileMessage(path, "cannot read tile at (" + std::to_string(x0) + ", " +
                                                        std::to_string(y0) + "): " + messages.reason()));
        }
        const uint32_t w = std::min(tileWidth, width - x0), h = std::min(tileHeight, height - y0);
        for (uint32_t y = 0; y < h; ++y) {
          convert(buffer.data() + std::size_t(y) * tileWidth * bytes, image.row(int(y0 + y)) + x0, w);
        }
      }
    }
  } else {
    std::vector<unsigned char> buffer(std::size_t(TIFFScanlineSize64(tiff)) + 16);
    for (uint32_t y = 0; y < height; ++y) {
      if (TIFFReadScanline(tiff, buffer.data(), y, 0) < 0) {
        throw InvalidInputError(fileMessage(path, "cannot read row " + std::to_string(y) + ": " + messages.reason()));
      }
      convert(buffer.data(), image.row(int(y)), width);
    }
  }
  if (info) *info = std::move(found);
  return image;
}

}  // namespace unfurl
