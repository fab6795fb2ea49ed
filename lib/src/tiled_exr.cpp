// Tiled OpenEXR writers (single- and multi-part) and a small EXR reader (OpenEXR 3 C++ API). The file is written
// through a std::ofstream we own, so a failed final write (the tile offset table, written when the OpenEXR file object
// is destroyed, which swallows errors) is still seen in the stream's state.

#include <Imath/half.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfPartType.h>
#include <ImfStandardAttributes.h>
#include <ImfStdIO.h>
#include <ImfStringAttribute.h>
#include <ImfTileDescription.h>
#include <ImfTiledOutputFile.h>
#include <ImfTiledOutputPart.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <optional>
#include <string>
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

// The header of one tiled one-channel ("Y") image. `partName` (non-empty for multi-part files) is
// set with the part type before the metadata keys are checked against the header's attributes.
// `context` names the part in messages.
Imf::Header tiledHeader(const fs::path& path, std::int64_t width, std::int64_t height, int tileSize,
                        TileSampleType sampleType, ExrCompression compression, const ImageMetadata& metadata,
                        const std::string& partName, const std::string& context) {
  if (sampleType != TileSampleType::Float16 && sampleType != TileSampleType::Float32) {
    throw InvalidInputError(fileMessage(path, context + "EXR samples are half or float"));
  }
  Imf::Header header(int(width), int(height), 1.0f, Imath::V2f(0, 0), 1.0f, Imf::RANDOM_Y, exrCompression(compression));
  header.channels().insert("Y", Imf::Channel(sampleType == TileSampleType::Float16 ? Imf::HALF : Imf::FLOAT));
  header.setTileDescription(
      Imf::TileDescription(unsigned(tileSize), unsigned(tileSize), Imf::ONE_LEVEL, Imf::ROUND_DOWN));
  if (!partName.empty()) {
    header.setName(partName);
    header.setType(Imf::TILEDIMAGE);
  }
  for (const auto& [key, value] : metadata.values) {
    // "name" and "type" belong to multi-part files (the reader keeps them out of the metadata).
    if (key.empty() || key == "comments" || key == "software" || key == "name" || key == "type" ||
        header.find(key) != header.end()) {
      throw InvalidInputError(
          fileMessage(path, context + "metadata key '" + key + "' is empty or names a standard EXR header attribute"));
    }
    header.insert(key, Imf::StringAttribute(value));
  }
  if (!metadata.description.empty()) Imf::addComments(header, metadata.description);
  header.insert("software", Imf::StringAttribute(detail::softwareName()));
  return header;
}

// One EXR file being written, single- or multi-part: the temporary and the stream we own, a record
// of written tiles per part, and the one tile held. Members are destroyed in reverse order: the
// OpenEXR objects (which write the offset tables) before the stream, the temporary last.
struct ExrFile {
  ExrFile(fs::path target, std::int64_t w, std::int64_t h, int t, std::vector<TileSampleType> partTypes,
          std::vector<std::string> partNames)
      : width(w),
        height(h),
        tileSize(t),
        types(std::move(partTypes)),
        names(std::move(partNames)),
        output(std::move(target)) {
    const int tilesX = int((w + t - 1) / t), tilesY = int((h + t - 1) / t);
    trackers.assign(types.size(), detail::TileTracker(tilesX, tilesY));
  }
  const fs::path& path() const { return output.target(); }
  std::string context(std::size_t part) const { return names[part].empty() ? "" : "part '" + names[part] + "': "; }

  // Opens the temporary for writing. \throw IoError.
  void open() {
    os.open(output.path(), std::ios::binary | std::ios::trunc);
    if (!os) fail("cannot open the temporary output file");
    stream.emplace(os, output.path().c_str());
  }
  // Closes the OpenEXR file and the stream; true if everything reached the file.
  bool close() noexcept {
    parts.clear();
    single.reset();  // writes the tile offset table
    multi.reset();   // writes every part's offset table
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

  void writeTile(std::size_t part, int tx, int ty, const float* data, std::size_t rowStride) {
    if (broken) throw InvalidInputError(fileMessage(path(), "the writer failed or was committed"));
    detail::TileTracker& tracker = trackers[part];
    const std::string where = context(part);
    if (tx < 0 || ty < 0 || tx >= tracker.tilesX() || ty >= tracker.tilesY()) tracker.mark(path(), tx, ty, where);
    const std::int64_t t = tileSize, x0 = tx * t, y0 = ty * t;
    const std::size_t w = std::size_t(std::min(t, width - x0)), h = std::size_t(std::min(t, height - y0));
    if (!data) throw InvalidInputError(fileMessage(path(), where + "tile data is null"));
    if (rowStride < w * sizeof(float) || rowStride % sizeof(float) != 0) {
      throw InvalidInputError(fileMessage(path(), where + "row stride " + std::to_string(rowStride) +
                                                      " is not a multiple of 4 at least a " + std::to_string(w) +
                                                      " px tile row"));
    }
    tracker.mark(path(), tx, ty, where);
    const bool isHalf = types[part] == TileSampleType::Float16;
    const std::size_t bytes = isHalf ? sizeof(Imath::half) : sizeof(float);
    tile.resize(std::size_t(t) * std::size_t(t) * bytes);
    const std::size_t inRow = rowStride / sizeof(float);
    for (std::size_t y = 0; y < h; ++y) {
      const float* in = data + y * inRow;
      if (isHalf) {
        auto* out = reinterpret_cast<Imath::half*>(tile.data()) + y * w;
        for (std::size_t x = 0; x < w; ++x) out[x] = Imath::half(in[x]);
      } else {
        std::memcpy(tile.data() + y * w * bytes, in, w * bytes);
      }
    }
    const std::string which = "tile (" + std::to_string(tx) + ", " + std::to_string(ty) + ")";
    try {
      Imf::FrameBuffer frame;
      // Tile coordinates: the slice's (0, 0) is the tile's top-left pixel.
      frame.insert("Y", Imf::Slice(isHalf ? Imf::HALF : Imf::FLOAT, reinterpret_cast<char*>(tile.data()), bytes,
                                   w * bytes, 1, 1, 0.0, true, true));
      if (single) {
        single->setFrameBuffer(frame);
        single->writeTile(tx, ty);
      } else {
        parts[part]->setFrameBuffer(frame);
        parts[part]->writeTile(tx, ty);
      }
    } catch (const std::exception& e) {
      fail(where + "cannot write " + which + ": OpenEXR: " + e.what());
    }
    if (!os.good()) fail(where + "cannot write " + which);
  }

  void commit() {
    if (broken) throw InvalidInputError(fileMessage(path(), "the writer failed or was committed"));
    broken = true;
    try {
      for (std::size_t p = 0; p < trackers.size(); ++p) trackers[p].checkComplete(path(), context(p));
    } catch (...) {
      close();
      output.discard();
      throw;
    }
    if (!close()) fail("write failed while closing");
    output.commit();
    tile = {};
  }

  std::int64_t width, height;
  int tileSize;
  std::vector<TileSampleType> types;  // per part
  std::vector<std::string> names;     // per part (empty for a single-part file)
  TemporaryOutput output;             // declared before the stream: removed after it is closed
  std::vector<detail::TileTracker> trackers;
  std::ofstream os;
  std::optional<Imf::StdOFStream> stream;
  std::unique_ptr<Imf::MultiPartOutputFile> multi;
  std::unique_ptr<Imf::TiledOutputFile> single;
  std::vector<std::unique_ptr<Imf::TiledOutputPart>> parts;
  bool broken = false;
  std::vector<unsigned char> tile;  // the one tile held (half or float)
};

}  // namespace

struct TiledExrWriter::Impl : ExrFile {
  using ExrFile::ExrFile;
};

TiledExrWriter::TiledExrWriter(fs::path path, std::int64_t width, std::int64_t height, TiledExrOptions options) {
  detail::checkTiledLayout(path, width, height, options.tileSize, options.channels);
  const Imf::Header header = tiledHeader(path, width, height, options.tileSize, options.sampleType, options.compression,
                                         options.metadata, "", "");
  m_impl = std::make_unique<Impl>(std::move(path), width, height, options.tileSize,
                                  std::vector<TileSampleType>{options.sampleType}, std::vector<std::string>{""});
  Impl& s = *m_impl;
  s.open();
  try {
    s.single = std::make_unique<Imf::TiledOutputFile>(*s.stream, header, 0);
  } catch (const std::exception& e) {
    s.fail(std::string("OpenEXR: ") + e.what());
  }
}

TiledExrWriter::~TiledExrWriter() = default;

int TiledExrWriter::tilesX() const noexcept { return m_impl->trackers[0].tilesX(); }
int TiledExrWriter::tilesY() const noexcept { return m_impl->trackers[0].tilesY(); }

void TiledExrWriter::writeTile(int tx, int ty, const float* data, std::size_t rowStride) {
  m_impl->writeTile(0, tx, ty, data, rowStride);
}

void TiledExrWriter::commit() { m_impl->commit(); }

// --- multi-part writer ----------------------------------------------------------------------------

struct MultiPartExrWriter::Impl : ExrFile {
  using ExrFile::ExrFile;
};

MultiPartExrWriter::MultiPartExrWriter(fs::path path, std::int64_t width, std::int64_t height, int tileSize,
                                       std::vector<ExrPartOptions> parts) {
  detail::checkTiledLayout(path, width, height, tileSize, 1);
  constexpr std::size_t kMaxParts = 10000;
  if (parts.empty() || parts.size() > kMaxParts) {
    throw InvalidInputError(fileMessage(
        path, "a multi-part EXR file takes 1 to 10000 parts, " + std::to_string(parts.size()) + " were given"));
  }
  // Every tile of every part is one chunk: the offset tables must stay addressable.
  const std::int64_t tiles = ((width + tileSize - 1) / tileSize) * ((height + tileSize - 1) / tileSize);
  if (tiles * std::int64_t(parts.size()) > kMaxTiles) {
    throw InvalidInputError(fileMessage(path, std::to_string(parts.size()) + " parts of " + std::to_string(tiles) +
                                                  " tiles exceed the limit of 2^24 tiles: use larger tiles"));
  }
  std::vector<Imf::Header> headers;
  std::vector<TileSampleType> types;
  std::vector<std::string> names;
  for (std::size_t p = 0; p < parts.size(); ++p) {
    const ExrPartOptions& part = parts[p];
    const std::string context = "part " + std::to_string(p) + " '" + part.name + "': ";
    if (part.name.empty()) throw InvalidInputError(fileMessage(path, context + "the part name is empty"));
    for (std::size_t q = 0; q < p; ++q) {
      if (names[q] == part.name) {
        throw InvalidInputError(fileMessage(path, context + "the name is already used by part " + std::to_string(q)));
      }
    }
    headers.push_back(tiledHeader(path, width, height, tileSize, part.sampleType, part.compression, part.metadata,
                                  part.name, context));
    types.push_back(part.sampleType);
    names.push_back(part.name);
  }
  m_impl = std::make_unique<Impl>(std::move(path), width, height, tileSize, std::move(types), std::move(names));
  Impl& s = *m_impl;
  s.open();
  try {
    s.multi = std::make_unique<Imf::MultiPartOutputFile>(*s.stream, headers.data(), int(headers.size()), false, 0);
    for (std::size_t p = 0; p < headers.size(); ++p) {
      s.parts.push_back(std::make_unique<Imf::TiledOutputPart>(*s.multi, int(p)));
    }
  } catch (const std::exception& e) {
    s.fail(std::string("OpenEXR: ") + e.what());
  }
}

MultiPartExrWriter::~MultiPartExrWriter() = default;

int MultiPartExrWriter::partCount() const noexcept { return int(m_impl->types.size()); }
int MultiPartExrWriter::tilesX() const noexcept { return m_impl->trackers[0].tilesX(); }
int MultiPartExrWriter::tilesY() const noexcept { return m_impl->trackers[0].tilesY(); }

void MultiPartExrWriter::writeTile(int part, int tx, int ty, const float* data, std::size_t rowStride) {
  Impl& s = *m_impl;
  if (part < 0 || part >= partCount()) {
    throw InvalidInputError(fileMessage(
        s.path(), "part " + std::to_string(part) + " is outside the file's " + std::to_string(partCount()) + " parts"));
  }
  s.writeTile(std::size_t(part), tx, ty, data, rowStride);
}

void MultiPartExrWriter::commit() { m_impl->commit(); }

// --- reader ---------------------------------------------------------------------------------------

ImageF readExr(const fs::path& path, ExrInfo* info, int part) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(fileMessage(path, "no such file"));
  if (fs::is_directory(path, ec)) throw IoError(fileMessage(path, "is a folder, expected an EXR file"));
  try {
    Imf::MultiPartInputFile multi(path.c_str(), 0);
    if (part < 0 || part >= multi.parts()) {
      throw InvalidInputError(fileMessage(path, "part " + std::to_string(part) + " asked for, the file has " +
                                                    std::to_string(multi.parts()) + " part(s)"));
    }
    Imf::InputPart file(multi, part);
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
    found.parts = multi.parts();
    if (header.hasName()) found.name = header.name();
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
      } else if (name != "name" && name != "type") {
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
