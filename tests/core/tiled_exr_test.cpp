#include <Imath/half.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "test_support.hpp"
#include "tiled_image_fixtures.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/tiled_image.hpp"

using namespace unfurl;
namespace fs = std::filesystem;

namespace {

/// Known pattern, negative and positive, with values half represents exactly (multiples of 1/4 below 512).
float patternValue(int x, int y) { return float((x * 3 + y * 5) % 400) * 0.25f - 40.0f; }

void writePatternTile(TiledExrWriter& writer, int width, int height, int tile, int tx, int ty) {
  const int x0 = tx * tile, y0 = ty * tile;
  const int w = std::min(tile, width - x0), h = std::min(tile, height - y0);
  const std::size_t stride = std::size_t(w) + 2;  // padded rows
  std::vector<float> buffer(stride * std::size_t(h), -999.0f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) buffer[std::size_t(y) * stride + std::size_t(x)] = patternValue(x0 + x, y0 + y);
  writer.writeTile(tx, ty, buffer.data(), stride * sizeof(float));
}

using test::shuffledTiles;
using test::unwritableFolder;

void writePatternFile(const fs::path& path, int width, int height, const TiledExrOptions& options, unsigned seed) {
  TiledExrWriter writer(path, width, height, options);
  for (auto [tx, ty] : shuffledTiles(writer.tilesX(), writer.tilesY(), seed)) {
    writePatternTile(writer, width, height, options.tileSize, tx, ty);
  }
  writer.commit();
}

}  // namespace

TEST(TiledExr, HalfAndFloatWithEveryCompressionRoundTripShuffledTilesExactly) {
  test::TempDir dir;
  const int width = 53, height = 35, tile = 16;
  for (TileSampleType type : {TileSampleType::Float16, TileSampleType::Float32}) {
    for (ExrCompression compression : {ExrCompression::None, ExrCompression::Zip, ExrCompression::Piz}) {
      SCOPED_TRACE(testing::Message() << "type " << int(type) << " compression " << int(compression));
      TiledExrOptions options;
      options.tileSize = tile;
      options.sampleType = type;
      options.compression = compression;
      writePatternFile(dir / "out.exr", width, height, options, 3u + unsigned(compression));
      ExrInfo info;
      const ImageF image = readExr(dir / "out.exr", &info);
      EXPECT_EQ(info.width, width);
      EXPECT_EQ(info.height, height);
      EXPECT_EQ(info.tileWidth, tile);
      EXPECT_EQ(info.sampleType, type);
      EXPECT_EQ(info.compression, compression);
      ASSERT_EQ(image.width(), width);
      ASSERT_EQ(image.height(), height);
      int wrong = 0;
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) wrong += image.at(x, y) != patternValue(x, y);
      EXPECT_EQ(wrong, 0);
      EXPECT_EQ(image.at(0, 0), -40.0f);
    }
  }
}

TEST(TiledExr, HalfRoundsFloatInputsToNearestHalf) {
  test::TempDir dir;
  TiledExrOptions options;
  options.tileSize = 16;
  TiledExrWriter writer(dir / "h.exr", 3, 1, options);
  const float values[3] = {0.1f, -1e6f, 65504.0f};
  writer.writeTile(0, 0, values, sizeof(values));
  writer.commit();
  const ImageF image = readExr(dir / "h.exr");
  EXPECT_EQ(image.at(0, 0), float(Imath::half(0.1f)));
  EXPECT_TRUE(std::isinf(image.at(1, 0)) && image.at(1, 0) < 0);
  EXPECT_EQ(image.at(2, 0), 65504.0f);
}

TEST(TiledExr, StoresMetadataAsStringAttributes) {
  test::TempDir dir;
  TiledExrOptions options;
  options.tileSize = 32;
  options.metadata.description = "{\"method\":\"trilinear\"}";
  options.metadata.values = {{"unfurl:scale", "2"}, {"unfurl:voxelSize", "7.91"}};
  writePatternFile(dir / "m.exr", 40, 40, options, 1);
  ExrInfo info;
  readExr(dir / "m.exr", &info);
  EXPECT_EQ(info.metadata.description, options.metadata.description);
  EXPECT_EQ(info.metadata.values, options.metadata.values);
  EXPECT_EQ(info.software.rfind("unfurl ", 0), 0u) << info.software;
}

TEST(TiledExr, SameTilesInTheSameOrderGiveIdenticalBytes) {
  test::TempDir dir;
  TiledExrOptions options;
  options.tileSize = 16;
  // RANDOM_Y stores tiles in write order: another order gives other bytes, identical pixels.
  test::expectBytesFollowTheTileOrder(
      dir, "exr", 11, [&](const fs::path& path, unsigned seed) { writePatternFile(path, 50, 33, options, seed); },
      [](const fs::path& path) { return readExr(path); });
}

TEST(TiledExr, MissingTileFailsCommitAndLeavesNoFile) {
  test::TempDir dir;
  TiledExrOptions options;
  options.tileSize = 16;
  TiledExrWriter writer(dir / "m.exr", 40, 20, options);
  test::expectAMissingTileFailsCommit(
      dir, "m.exr", 2, 0, [&](int tx, int ty) { writePatternTile(writer, 40, 20, 16, tx, ty); },
      [&] { writer.commit(); });
}

TEST(TiledExr, DestructionWithoutCommitLeavesNoFile) {
  test::TempDir dir;
  test::expectDestructionWithoutCommitLeavesNoFile(dir, [&] {
    auto writer = std::make_unique<TiledExrWriter>(dir / "d.exr", 20, 20, TiledExrOptions{});
    std::vector<float> tile(20 * 20, 0.5f);
    writer->writeTile(0, 0, tile.data(), 80);
    return writer;
  });
}

TEST(TiledExr, RejectsBadTilesSizesKeysAndFolders) {
  test::TempDir dir;
  TiledExrOptions options;
  options.tileSize = 16;
  TiledExrWriter writer(dir / "t.exr", 20, 20, options);
  std::vector<float> tile(16 * 16, 1.0f);
  test::expectTheTileChecks("t.exr", 0, 2, 64, 60,
                            [&](int tx, int ty, std::size_t stride) { writer.writeTile(tx, ty, tile.data(), stride); });

  test::expectError([&] { TiledExrWriter(dir / "no" / "x.exr", 20, 20, options); }, Status::Io,
                    {"x.exr", "does not exist"});
  const fs::path folder = unwritableFolder(dir);
  test::expectError([&] { TiledExrWriter(folder / "x.exr", 20, 20, options); }, Status::Io, {"cannot create"});
  fs::permissions(dir / "ro", fs::perms::owner_all);
  options.sampleType = TileSampleType::UInt16;
  test::expectError([&] { TiledExrWriter(dir / "x.exr", 20, 20, options); }, Status::InvalidInput, {"half or float"});
  options.sampleType = TileSampleType::Float32;
  options.metadata.values["dataWindow"] = "x";
  test::expectError([&] { TiledExrWriter(dir / "x.exr", 20, 20, options); }, Status::InvalidInput, {"'dataWindow'"});
  options.metadata.values = {{"software", "x"}};
  test::expectError([&] { TiledExrWriter(dir / "x.exr", 20, 20, options); }, Status::InvalidInput, {"'software'"});
  EXPECT_FALSE(fs::exists(dir / "x.exr"));
}

TEST(TiledExr, RefusesHugeDeclaredSizesFast) {
  test::TempDir dir;
  const std::int64_t huge = std::int64_t(1) << 31;
  test::expectError([&] { TiledExrWriter(dir / "h.exr", huge, huge, {}); }, Status::InvalidInput,
                    {"h.exr", "out of range"});
  test::expectError([&] { TiledExrWriter(dir / "h.exr", huge - 1, 1 << 20, {}); }, Status::InvalidInput,
                    {"2^38 pixels"});
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(TiledExr, ReaderReportsMissingAndInvalidFiles) {
  test::TempDir dir;
  EXPECT_THROW(readExr(dir / "missing.exr"), IoError);
  test::writeFile(dir / "bad.exr", "not an exr file");
  EXPECT_THROW(readExr(dir / "bad.exr"), InvalidInputError);
}

namespace {

// Part p holds patternValue + p, so a part read back from the wrong index shows.
std::vector<ExrPartOptions> threeParts() {
  std::vector<ExrPartOptions> parts(3);
  for (std::size_t p = 0; p < parts.size(); ++p) {
    parts[p].name = "layer_0" + std::to_string(p);
    parts[p].metadata.values["unfurl:layer_offset"] = std::to_string(int(p) * 2 - 2);
  }
  parts[1].sampleType = TileSampleType::Float32;
  parts[2].compression = ExrCompression::Piz;
  return parts;
}

void writeMultiPartPattern(const fs::path& path, int width, int height, int tile, unsigned seed) {
  MultiPartExrWriter writer(path, width, height, tile, threeParts());
  for (auto [tx, ty] : shuffledTiles(writer.tilesX(), writer.tilesY(), seed)) {
    for (int p = 0; p < writer.partCount(); ++p) {
      const int x0 = tx * tile, y0 = ty * tile;
      const int w = std::min(tile, width - x0), h = std::min(tile, height - y0);
      std::vector<float> buffer(std::size_t(w) * std::size_t(h));
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          buffer[std::size_t(y) * std::size_t(w) + std::size_t(x)] = patternValue(x0 + x, y0 + y) + float(p);
      writer.writeTile(p, tx, ty, buffer.data(), std::size_t(w) * sizeof(float));
    }
  }
  writer.commit();
}

}  // namespace

TEST(MultiPartExr, PartsComeBackInOrderWithTheirNamesAttributesAndValues) {
  test::TempDir dir;
  const int width = 45, height = 38, tile = 16;
  writeMultiPartPattern(dir / "stack.exr", width, height, tile, 7);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
  for (int p = 0; p < 3; ++p) {
    SCOPED_TRACE(p);
    ExrInfo info;
    const ImageF image = test::readLayerPart(dir / "stack.exr", p, 3, info);
    EXPECT_EQ(info.width, width);
    EXPECT_EQ(info.height, height);
    EXPECT_EQ(info.tileWidth, tile);
    EXPECT_EQ(info.sampleType, p == 1 ? TileSampleType::Float32 : TileSampleType::Float16);
    EXPECT_EQ(info.compression, p == 2 ? ExrCompression::Piz : ExrCompression::Zip);
    EXPECT_EQ(info.metadata.values.at("unfurl:layer_offset"), std::to_string(p * 2 - 2));
    EXPECT_EQ(info.metadata.values.count("name"), 0u);
    EXPECT_EQ(info.metadata.values.count("type"), 0u);
    EXPECT_EQ(info.software.rfind("unfurl ", 0), 0u);
    int wrong = 0;
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) wrong += image.at(x, y) != patternValue(x, y) + float(p);
    EXPECT_EQ(wrong, 0);
  }
  test::expectError([&] { readExr(dir / "stack.exr", nullptr, 3); }, Status::InvalidInput,
                    {"stack.exr", "part 3", "3 part(s)"});
  // A single-part file reads as one part without a name.
  writePatternFile(dir / "one.exr", 20, 20, {}, 1);
  ExrInfo info;
  readExr(dir / "one.exr", &info);
  EXPECT_EQ(info.parts, 1);
  EXPECT_EQ(info.name, "");
}

TEST(MultiPartExr, SameTilesInTheSameOrderGiveIdenticalBytes) {
  test::TempDir dir;
  test::expectBytesFollowTheTileOrder(
      dir, "exr", 5, [&](const fs::path& path, unsigned seed) { writeMultiPartPattern(path, 40, 33, 16, seed); },
      nullptr);
}

TEST(MultiPartExr, MissingTileOrDestructionLeavesNoFile) {
  test::TempDir dir;
  {
    MultiPartExrWriter writer(dir / "m.exr", 20, 20, 16, threeParts());
    std::vector<float> tile(16 * 16, 1.0f);
    for (int p = 0; p < 3; ++p)
      for (int ty = 0; ty < 2; ++ty)
        for (int tx = 0; tx < 2; ++tx)
          if (!(p == 1 && tx == 1 && ty == 0)) writer.writeTile(p, tx, ty, tile.data(), 64);
    test::expectError([&] { writer.commit(); }, Status::InvalidInput,
                      {"m.exr", "part 'layer_01'", "1 of 4 tiles", "(1, 0)"});
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
  {
    MultiPartExrWriter writer(dir / "d.exr", 20, 20, 16, threeParts());
    std::vector<float> tile(16 * 16, 1.0f);
    writer.writeTile(0, 0, 0, tile.data(), 64);
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(MultiPartExr, RejectsBadPartsTilesAndNames) {
  test::TempDir dir;
  MultiPartExrWriter writer(dir / "t.exr", 20, 20, 16, threeParts());
  std::vector<float> tile(16 * 16, 1.0f);
  test::expectError([&] { writer.writeTile(3, 0, 0, tile.data(), 64); }, Status::InvalidInput,
                    {"t.exr", "part 3", "3 parts"});
  test::expectError([&] { writer.writeTile(-1, 0, 0, tile.data(), 64); }, Status::InvalidInput, {"part -1"});
  test::expectError([&] { writer.writeTile(2, 0, 2, tile.data(), 64); }, Status::InvalidInput,
                    {"part 'layer_02'", "(0, 2)"});
  writer.writeTile(1, 0, 0, tile.data(), 64);
  test::expectError([&] { writer.writeTile(1, 0, 0, tile.data(), 64); }, Status::InvalidInput,
                    {"'layer_01'", "written twice"});
  test::expectError([&] { writer.writeTile(0, 0, 0, tile.data(), 60); }, Status::InvalidInput, {"row stride 60"});

  std::vector<ExrPartOptions> parts = threeParts();
  parts[2].name = "layer_00";
  test::expectError([&] { MultiPartExrWriter(dir / "x.exr", 20, 20, 16, parts); }, Status::InvalidInput,
                    {"x.exr", "part 2 'layer_00'", "already used by part 0"});
  parts = threeParts();
  parts[1].name.clear();
  test::expectError([&] { MultiPartExrWriter(dir / "x.exr", 20, 20, 16, parts); }, Status::InvalidInput,
                    {"part 1", "empty"});
  parts = threeParts();
  parts[0].sampleType = TileSampleType::UInt8;
  test::expectError([&] { MultiPartExrWriter(dir / "x.exr", 20, 20, 16, parts); }, Status::InvalidInput,
                    {"part 0 'layer_00'", "half or float"});
  parts = threeParts();
  parts[2].metadata.values["type"] = "scanlineimage";
  test::expectError([&] { MultiPartExrWriter(dir / "x.exr", 20, 20, 16, parts); }, Status::InvalidInput, {"'type'"});
  test::expectError([&] { MultiPartExrWriter(dir / "x.exr", 20, 20, 16, {}); }, Status::InvalidInput,
                    {"1 to 10000 parts"});
  test::expectError([&] { MultiPartExrWriter(dir / "x.exr", 20, 20, 24, threeParts()); }, Status::InvalidInput,
                    {"tile size 24"});
  test::expectError([&] { MultiPartExrWriter(dir / "no" / "x.exr", 20, 20, 16, threeParts()); }, Status::Io,
                    {"does not exist"});
  EXPECT_FALSE(fs::exists(dir / "x.exr"));
}
