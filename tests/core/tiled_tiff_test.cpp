#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <numeric>
#include <random>
#include <vector>

#include "test_support.hpp"
#include "tiled_image_fixtures.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/tiled_image.hpp"

using namespace unfurl;
namespace fs = std::filesystem;

namespace {

/// The known pattern: distinct per pixel, reaching the type's extremes.
double patternValue(TileSampleType type, int x, int y) {
  switch (type) {
    case TileSampleType::UInt8: return (x * 7 + y * 13) % 256;
    case TileSampleType::UInt16: return (x == 0 && y == 0) ? 65535 : (x * 977 + y * 331) % 65536;
    default: return (x - 20) * 0.25 + y * -1.5e3 + (x == 1 && y == 2 ? 1e30 : 0);
  }
}

std::size_t bytesOf(TileSampleType type) {
  return type == TileSampleType::UInt8 ? 1 : type == TileSampleType::UInt16 ? 2 : 4;
}

/// Writes tile (tx, ty) of the pattern with a row stride larger than needed (rows padded by 3 samples).
void writePatternTile(TiledTiffWriter& writer, TileSampleType type, int width, int height, int tile, int tx, int ty) {
  const int x0 = tx * tile, y0 = ty * tile;
  const int w = std::min(tile, width - x0), h = std::min(tile, height - y0);
  const std::size_t bytes = bytesOf(type), stride = (std::size_t(w) + 3) * bytes;
  std::vector<unsigned char> buffer(stride * std::size_t(h), 0xAB);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      unsigned char* p = buffer.data() + std::size_t(y) * stride + std::size_t(x) * bytes;
      const double v = patternValue(type, x0 + x, y0 + y);
      if (type == TileSampleType::UInt8) {
        *p = std::uint8_t(v);
      } else if (type == TileSampleType::UInt16) {
        const std::uint16_t s = std::uint16_t(v);
        std::memcpy(p, &s, 2);
      } else {
        const float f = float(v);
        std::memcpy(p, &f, 4);
      }
    }
  }
  writer.writeTile(tx, ty, buffer.data(), stride);
}

using test::shuffledTiles;
using test::unwritableFolder;

void writePatternFile(const fs::path& path, int width, int height, const TiledTiffOptions& options, unsigned seed) {
  TiledTiffWriter writer(path, width, height, options);
  for (auto [tx, ty] : shuffledTiles(writer.tilesX(), writer.tilesY(), seed)) {
    writePatternTile(writer, options.sampleType, width, height, options.tileSize, tx, ty);
  }
  writer.commit();
}

}  // namespace

TEST(TiledTiff, EveryTypeAndCompressionRoundTripsShuffledTilesExactly) {
  test::TempDir dir;
  const int width = 70, height = 37, tile = 16;  // not multiples of the tile size
  for (TileSampleType type : {TileSampleType::UInt8, TileSampleType::UInt16, TileSampleType::Float32}) {
    for (TiffCompression compression : {TiffCompression::None, TiffCompression::Lzw, TiffCompression::Deflate}) {
      SCOPED_TRACE(testing::Message() << "type " << int(type) << " compression " << int(compression));
      TiledTiffOptions options;
      options.tileSize = tile;
      options.sampleType = type;
      options.compression = compression;
      const fs::path path = dir / "out.tif";
      writePatternFile(path, width, height, options, 7u + unsigned(type));
      TiffInfo info;
      const ImageF image = readTiffAsFloat(path, &info);
      EXPECT_EQ(info.width, width);
      EXPECT_EQ(info.height, height);
      EXPECT_EQ(info.tileWidth, tile);
      EXPECT_EQ(info.tileHeight, tile);
      EXPECT_EQ(info.sampleType, type);
      EXPECT_EQ(info.compression, compression);
      EXPECT_FALSE(info.bigTiff);
      ASSERT_EQ(image.width(), width);
      ASSERT_EQ(image.height(), height);
      int wrong = 0;
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) wrong += image.at(x, y) != float(patternValue(type, x, y));
      EXPECT_EQ(wrong, 0);
      if (type == TileSampleType::UInt16) {
        EXPECT_EQ(image.at(0, 0), 65535.0f);
      }
      if (type == TileSampleType::Float32) {
        EXPECT_LT(image.at(0, 5), 0.0f);
      }
    }
  }
}

TEST(TiledTiff, StoresMetadataAsJsonDescriptionAndSoftware) {
  test::TempDir dir;
  TiledTiffOptions options;
  options.tileSize = 32;
  options.sampleType = TileSampleType::UInt8;
  options.metadata.description = "render of \"scroll 1\"";
  options.metadata.values = {{"unfurl:scale", "2"}, {"unfurl:voxelSize", "7.91"}};
  writePatternFile(dir / "m.tif", 40, 40, options, 1);
  TiffInfo info;
  readTiffAsFloat(dir / "m.tif", &info);
  EXPECT_EQ(info.metadata.description, "render of \"scroll 1\"");
  EXPECT_EQ(info.metadata.values, options.metadata.values);
  EXPECT_EQ(info.software.rfind("unfurl ", 0), 0u) << info.software;
  const std::string bytes = test::readFile(dir / "m.tif");
  EXPECT_NE(bytes.find(R"("unfurl:scale":"2")"), std::string::npos);
}

TEST(TiledTiff, UsesBigTiffWhenForcedOrWhenTheFileMayExceedFourGigabytes) {
  test::TempDir dir;
  TiledTiffOptions options;
  options.tileSize = 16;
  options.forceBigTiff = true;
  writePatternFile(dir / "big.tif", 20, 20, options, 3);
  TiffInfo info;
  const ImageF image = readTiffAsFloat(dir / "big.tif", &info);
  EXPECT_TRUE(info.bigTiff);
  EXPECT_EQ(image.at(19, 19), float(patternValue(TileSampleType::UInt16, 19, 19)));
  EXPECT_EQ(test::readFile(dir / "big.tif").substr(0, 4), std::string("II+\0", 4));

  TiledTiffOptions u8;
  u8.sampleType = TileSampleType::UInt8;
  u8.compression = TiffCompression::None;
  EXPECT_FALSE(tiffNeedsBigTiff(20000, 10000, u8));  // 200 MB
  EXPECT_TRUE(tiffNeedsBigTiff(70000, 70000, u8));   // 4.9 GB
  u8.compression = TiffCompression::Lzw;             // LZW may expand by 1.5: 3 GB raw may not fit
  EXPECT_TRUE(tiffNeedsBigTiff(56000, 56000, u8));
  u8.compression = TiffCompression::None;
  EXPECT_FALSE(tiffNeedsBigTiff(56000, 56000, u8));
  TiledTiffOptions f32;
  f32.sampleType = TileSampleType::Float32;
  EXPECT_TRUE(tiffNeedsBigTiff(40000, 30000, f32));  // 4.8 GB
}

TEST(TiledTiff, SameTilesInTheSameOrderGiveIdenticalBytes) {
  test::TempDir dir;
  TiledTiffOptions options;
  options.tileSize = 16;
  options.compression = TiffCompression::Deflate;
  // Another order stores the tiles in another order: different bytes, identical pixels.
  test::expectBytesFollowTheTileOrder(
      dir, "tif", 11, [&](const fs::path& path, unsigned seed) { writePatternFile(path, 50, 33, options, seed); },
      [](const fs::path& path) { return readTiffAsFloat(path); });
}

TEST(TiledTiff, MissingTileFailsCommitAndLeavesNoFile) {
  test::TempDir dir;
  TiledTiffOptions options;
  options.tileSize = 16;
  TiledTiffWriter writer(dir / "m.tif", 40, 20, options);  // 3 x 2 tiles
  ASSERT_EQ(writer.tilesX(), 3);
  ASSERT_EQ(writer.tilesY(), 2);
  test::expectAMissingTileFailsCommit(
      dir, "m.tif", 1, 1, [&](int tx, int ty) { writePatternTile(writer, options.sampleType, 40, 20, 16, tx, ty); },
      [&] { writer.commit(); });
}

TEST(TiledTiff, DestructionWithoutCommitLeavesNoFile) {
  test::TempDir dir;
  test::expectDestructionWithoutCommitLeavesNoFile(dir, [&] {
    auto writer = std::make_unique<TiledTiffWriter>(dir / "d.tif", 20, 20, TiledTiffOptions{});
    std::vector<std::uint16_t> tile(20 * 20, 5);
    writer->writeTile(0, 0, tile.data(), 40);
    return writer;
  });
}

TEST(TiledTiff, RejectsBadTilesSizesAndFolders) {
  test::TempDir dir;
  TiledTiffOptions options;
  options.tileSize = 16;
  TiledTiffWriter writer(dir / "t.tif", 20, 20, options);
  std::vector<std::uint16_t> tile(16 * 16, 1);
  test::expectTheTileChecks("t.tif", 2, 0, 32, 30,
                            [&](int tx, int ty, std::size_t stride) { writer.writeTile(tx, ty, tile.data(), stride); });

  test::expectError([&] { TiledTiffWriter(dir / "no" / "x.tif", 20, 20, options); }, Status::Io,
                    {"x.tif", "does not exist"});
  test::expectError([&] { TiledTiffWriter(dir.path(), 20, 20, options); }, Status::Io, {"is a folder"});
  options.tileSize = 20;
  test::expectError([&] { TiledTiffWriter(dir / "x.tif", 20, 20, options); }, Status::InvalidInput, {"tile size 20"});
  options.tileSize = 16;
  options.sampleType = TileSampleType::Float16;
  test::expectError([&] { TiledTiffWriter(dir / "x.tif", 20, 20, options); }, Status::InvalidInput, {"half"});
  options.sampleType = TileSampleType::UInt8;
  options.channels = 3;
  test::expectError([&] { TiledTiffWriter(dir / "x.tif", 20, 20, options); }, Status::InvalidInput, {"1 channel"});
  options.channels = 1;
  options.metadata.values["description"] = "x";
  test::expectError([&] { TiledTiffWriter(dir / "x.tif", 20, 20, options); }, Status::InvalidInput, {"reserved"});
  EXPECT_FALSE(fs::exists(dir / "x.tif"));
}

TEST(TiledTiff, UnwritableFolderIsAnIoError) {
  test::TempDir dir;
  const fs::path folder = unwritableFolder(dir);
  test::expectError([&] { TiledTiffWriter(folder / "x.tif", 20, 20, {}); }, Status::Io, {"x.tif", "cannot create"});
  fs::permissions(dir / "ro", fs::perms::owner_all);
}

TEST(TiledTiff, RefusesHugeDeclaredSizesFast) {
  test::TempDir dir;
  const std::int64_t huge = std::int64_t(1) << 31;
  test::expectError([&] { TiledTiffWriter(dir / "h.tif", huge, huge, {}); }, Status::InvalidInput,
                    {"h.tif", "out of range"});
  test::expectError([&] { TiledTiffWriter(dir / "h.tif", huge - 1, huge - 1, {}); }, Status::InvalidInput,
                    {"2^38 pixels"});
  TiledTiffOptions small;
  small.tileSize = 16;
  test::expectError([&] { TiledTiffWriter(dir / "h.tif", 1 << 17, 1 << 17, small); }, Status::InvalidInput,
                    {"2^24 tiles"});
  test::expectError([&] { TiledTiffWriter(dir / "h.tif", 0, 10, {}); }, Status::InvalidInput, {"out of range"});
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(TiledTiff, ReaderReportsMissingAndInvalidFiles) {
  test::TempDir dir;
  EXPECT_THROW(readTiffAsFloat(dir / "missing.tif"), IoError);
  test::writeFile(dir / "bad.tif", "not a tiff at all");
  EXPECT_THROW(readTiffAsFloat(dir / "bad.tif"), IoError);
}
