// Tiled OpenEXR writer and a small EXR reader (OpenEXR 3 C++ API). The file is written through a
// std::ofstream we own, so a failed final write (the tile offset table, written when the OpenEXR file
// object is destroyed, which swallows errors) is still seen in the stream's state.

#include <Imath/half.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStdIO.h>
#include <ImfStringAttribute.h>
#include <ImfTileDescription.h>
#include <ImfTiledOutputFile.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <optional>
#include <vector>

#include "tiled_output.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/tiled_image.hpp"

namespace unfurl {
namespace {

namespace fs = std::filesystem;

Imf::Compression exrCompression(ExrCompression compression) {
  switch (compression) {
    case ExrCompression::None: return Imf::NO_COMPRESSION;
    case ExrCompression::Zip: return Imf::ZIP_COMPRESSION;
    case ExrCompression::Piz: return Imf::PIZ_COMPRESSION;
  }
  return Imf::NO_COMPRESSION;
}

}  // namespace

struct TiledExrWriter::Impl {
  Impl(fs::path target, std::int64_t w, std::int64_t h, TiledExrOptions o)
      : options(std::move(o)),
        width(w),
        height(h),
        output(std::move(target)),
        tracker(int((w + options.tileSize - 1) / options.tileSize),
                int((h + options.tileSize - 1) / options.tileSize)) {}
  const fs::path& path() const { return output.target(); }
  /// Closes the OpenEXR file and the stream; true if everything reached the file.
  bool close() noexcept {
    file.reset();  // writes the tile offset table
    stream.reset();
    if (!os.is_open()) return false;
    os.flush();
    const bool good = os.good();
    os.close();
    return good && !os.fail();
  }
  [[noreturn]] void fail(const std::string& what) {
    close();
    output.discard();
    broken = true;
    throw IoError(fileMessage(path(), what));
  }

  TiledExrOptions options;
  std::int64_t width, height;
  TemporaryOutput output;  // declared first: removed after the stream is closed
  detail::TileTracker tracker;
  std::ofstream os;
  std::optional<Imf::StdOFStream> stream;
  std::unique_ptr<Imf::TiledOutputFile> file;
  bool broken = false;
  std::vector<unsigned char> tile;  // the one tile held (half or float)
};

TiledExrWriter::TiledExrWriter(fs::path path, std::int64_t width, std::int64_t height, TiledExrOptions options) {
  detail::checkTiledLayout(path, width, height, options.tileSize, options.channels);
  if (options.sampleType != TileSampleType::Float16 && options.sampleType != TileSampleType::Float32) {
    throw InvalidInputError(fileMessage(path, "EXR samples are half or float"));
  }
  Imf::Header header(int(width), int(height), 1.0f, Imath::V2f(0, 0), 1.0f, Imf::RANDOM_Y,
                     exrCompression(options.compression));
  header.channels().insert("Y", Imf::Channel(options.sampleType == TileSampleType::Float16 ? Imf::HALF : Imf::FLOAT));
  header.setTileDescription(
      Imf::TileDescription(unsigned(options.tileSize), unsigned(options.tileSize), Imf::ONE_LEVEL, Imf::ROUND_DOWN));
  for (const auto& [key, value] : options.metadata.values) {
    if (key.empty() || key == "comments" || key == "software" || header.find(key) != header.end()) {
      throw InvalidInputError(
          fileMessage(path, "metadata key '" + key + "' is empty or names a standard EXR header attribute"));
    }
    header.insert(key, Imf::StringAttribute(value));
  }
  if (!options.metadata.description.empty()) Imf::addComments(header, options.metadata.description);
  header.insert("software", Imf::StringAttribute(detail::softwareName()));

  m_impl = std::make_unique<Impl>(std::move(path), width, height, std::move(options));
  Impl& s = *m_impl;
  s.os.open(s.output.path(), std::ios::binary | std::ios::trunc);
  if (!s.os) s.fail("cannot open the temporary output file");
  try {
    s.stream.emplace(s.os, s.output.path().c_str());
    s.file = std::make_unique<Imf::TiledOutputFile>(*s.stream, header, 0);
  } catch (const std::exception& e) {
    s.fail(std::string("OpenEXR: ") + e.what());
  }
}

TiledExrWriter::~TiledExrWriter() = default;

int TiledExrWriter::tilesX() const noexcept { return m_impl->tracker.tilesX(); }
int TiledExrWriter::tilesY() const noexcept { return m_impl->tracker.tilesY(); }

void TiledExrWriter::writeTile(int tx, int ty, const float* data, std::size_t rowStride) {
  Impl& s = *m_impl;
  if (s.broken) throw InvalidInputError(fileMessage(s.path(), "the writer failed or was committed"));
  if (tx < 0 || ty < 0 || tx >= tilesX() || ty >= tilesY()) s.tracker.mark(s.path(), tx, ty);  // throws
  const std::int64_t t = s.options.tileSize, x0 = tx * t, y0 = ty * t;
  const std::size_t w = std::size_t(std::min(t, s.width - x0)), h = std::size_t(std::min(t, s.height - y0));
  if (!data) throw InvalidInputError(fileMessage(s.path(), "tile data is null"));
  if (rowStride < w * sizeof(float) || rowStride % sizeof(float) != 0) {
    throw InvalidInputError(fileMessage(s.path(), "row stride " + std::to_string(rowStride) +
                                                      " is not a multiple of 4 at least a " + std::to_string(w) +
                                                      " px tile row"));
  }
  s.tracker.mark(s.path(), tx, ty);
  const bool isHalf = s.options.sampleType == TileSampleType::Float16;
  const std::size_t bytes = isHalf ? sizeof(Imath::half) : sizeof(float);
  s.tile.resize(std::size_t(t) * std::size_t(t) * bytes);
  const std::size_t inRow = rowStride / sizeof(float);
  for (std::size_t y = 0; y < h; ++y) {
    const float* in = data + y * inRow;
    if (isHalf) {
      auto* out = reinterpret_cast<Imath::half*>(s.tile.data()) + y * w;
      for (std::size_t x = 0; x < w; ++x) out[x] = Imath::half(in[x]);
    } else {
      std::memcpy(s.tile.data() + y * w * bytes, in, w * bytes);
    }
  }
  try {
    Imf::FrameBuffer frame;
    // Tile coordinates: the slice's (0, 0) is the tile's top-left pixel.
    frame.insert("Y", Imf::Slice(isHalf ? Imf::HALF : Imf::FLOAT, reinterpret_cast<char*>(s.tile.data()), bytes,
                                 w * bytes, 1, 1, 0.0, true, true));
    s.file->setFrameBuffer(frame);
    s.file->writeTile(tx, ty);
  } catch (const std::exception& e) {
    s.fail("cannot write tile (" + std::to_string(tx) + ", " + std::to_string(ty) + "): OpenEXR: " + e.what());
  }
  if (!s.os.good()) s.fail("cannot write tile (" + std::to_string(tx) + ", " + std::to_string(ty) + ")");
}

void TiledExrWriter::commit() {
  Impl& s = *m_impl;
  if (s.broken) throw InvalidInputError(fileMessage(s.path(), "the writer failed or was committed"));
  s.broken = true;
  try {
    s.tracker.checkComplete(s.path());
  } catch (...) {
    s.close();
    s.output.discard();
    throw;
  }
  if (!s.close()) s.fail("write failed while closing");
  s.output.commit();
  s.tile = {};
}

// --- reader ---------------------------------------------------------------------------------------

ImageF readExr(const fs::path& path, ExrInfo* info) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(fileMessage(path, "no such file"));
  if (fs::is_directory(path, ec)) throw IoError(fileMessage(path, "is a folder, expected an EXR file"));
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i window = header.dataWindow();
    const std::int64_t width = std::int64_t(window.max.x) - window.min.x + 1;
    const std::int64_t height = std::int64_t(window.max.y) - window.min.y + 1;
    const Imf::Channel* channel = header.channels().findChannel("Y");
    if (!channel) throw InvalidInputError(fileMessage(path, "no channel 'Y'"));
    if (width < 1 || height < 1) throw InvalidInputError(fileMessage(path, "empty data window"));
    if (width * height > (std::int64_t(1) << 28)) {
      throw OutOfMemoryError(fileMessage(
          path, std::to_string(width) + " x " + std::to_string(height) + " pixels exceed the reader's limit of 2^28"));
    }
    ExrInfo found;
    found.width = width;
    found.height = height;
    if (header.hasTileDescription()) {
      found.tileWidth = int(header.tileDescription().xSize);
      found.tileHeight = int(header.tileDescription().ySize);
    }
    found.sampleType = channel->type == Imf::HALF ? TileSampleType::Float16 : TileSampleType::Float32;
    found.compression = header.compression() == Imf::ZIP_COMPRESSION   ? ExrCompression::Zip
                        : header.compression() == Imf::PIZ_COMPRESSION ? ExrCompression::Piz
                                                                       : ExrCompression::None;
    for (auto it = header.begin(); it != header.end(); ++it) {
      const auto* text = dynamic_cast<const Imf::StringAttribute*>(&it.attribute());
      if (!text) continue;
      const std::string name = it.name();
      if (name == "comments") {
        found.metadata.description = text->value();
      } else if (name == "software") {
        found.software = text->value();
      } else {
        found.metadata.values[name] = text->value();
      }
    }
    ImageF image(int(width), int(height), 1);
    Imf::FrameBuffer frame;
    frame.insert("Y", Imf::Slice::Make(Imf::FLOAT, image.data(), window));
    file.setFrameBuffer(frame);
    file.readPixels(window.min.y, window.max.y);
    if (info) *info = std::move(found);
    return image;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InvalidInputError(fileMessage(path, std::string("not a readable EXR file: ") + e.what()));
  }
}

}  // namespace unfurl
