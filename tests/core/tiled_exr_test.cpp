#include <Imath/half.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "test_support.hpp"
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

std::vector<std::pair<int, int>> shuffledTiles(int tilesX, int tilesY, unsigned seed) {
  std::vector<std::pair<int, int>> order;
  for (int ty = 0; ty < tilesY; ++ty)
    for (int tx = 0; tx < tilesX; ++tx) order.emplace_back(tx, ty);
  std::mt19937 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  return order;
}

void writePatternFile(const fs::path& path, int width, int height, const TiledExrOptions& options, unsigned seed) {
  TiledExrWriter writer(path, width, height, options);
  for (auto [tx, ty] : shuffledTiles(writer.tilesX(), writer.tilesY(), seed)) {
    writePatternTile(writer, width, height, options.tileSize, tx, ty);
  }
  writer.commit();
}

fs::path unwritableFolder(const test::TempDir& dir) {
  fs::create_directory(dir / "ro");
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
  std::FILE* probe = std::fopen((dir / "ro" / "probe").c_str(), "wb");
  if (!probe) return dir / "ro";
  std::fclose(probe);
  return "/proc";  // root: permissions are not enforced, /proc refuses new files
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
  writePatternFile(dir / "a.exr", 50, 33, options, 11);
  writePatternFile(dir / "b.exr", 50, 33, options, 11);
  EXPECT_EQ(test::readFile(dir / "a.exr"), test::readFile(dir / "b.exr"));
  // RANDOM_Y stores tiles in write order: another order gives other bytes, identical pixels.
  writePatternFile(dir / "c.exr", 50, 33, options, 12);
  EXPECT_NE(test::readFile(dir / "a.exr"), test::readFile(dir / "c.exr"));
  const ImageF a = readExr(dir / "a.exr"), c = readExr(dir / "c.exr");
  EXPECT_TRUE(std::equal(a.data(), a.data() + a.size(), c.data()));
}

TEST(TiledExr, MissingTileFailsCommitAndLeavesNoFile) {
  test::TempDir dir;
  TiledExrOptions options;
  options.tileSize = 16;
  TiledExrWriter writer(dir / "m.exr", 40, 20, options);
  for (auto [tx, ty] : shuffledTiles(3, 2, 5)) {
    if (tx == 2 && ty == 0) continue;
    writePatternTile(writer, 40, 20, 16, tx, ty);
  }
  test::expectError([&] { writer.commit(); }, Status::InvalidInput, {"m.exr", "1 of 6 tiles", "(2, 0)"});
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(TiledExr, DestructionWithoutCommitLeavesNoFile) {
  test::TempDir dir;
  {
    TiledExrWriter writer(dir / "d.exr", 20, 20, {});
    std::vector<float> tile(20 * 20, 0.5f);
    writer.writeTile(0, 0, tile.data(), 80);
    EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(TiledExr, RejectsBadTilesSizesKeysAndFolders) {
  test::TempDir dir;
  TiledExrOptions options;
  options.tileSize = 16;
  TiledExrWriter writer(dir / "t.exr", 20, 20, options);
  std::vector<float> tile(16 * 16, 1.0f);
  test::expectError([&] { writer.writeTile(0, 2, tile.data(), 64); }, Status::InvalidInput, {"t.exr", "(0, 2)"});
  test::expectError([&] { writer.writeTile(0, 0, tile.data(), 60); }, Status::InvalidInput, {"row stride 60"});
  writer.writeTile(0, 0, tile.data(), 64);
  test::expectError([&] { writer.writeTile(0, 0, tile.data(), 64); }, Status::InvalidInput, {"written twice"});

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
