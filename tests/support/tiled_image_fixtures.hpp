#pragma once
// What the tiled image writers' tests (TIFF, EXR, multi-part EXR) share: tile orders, a folder that
// refuses new files, and the checks every tiled writer must pass.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <random>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/tiled_image.hpp"

namespace unfurl::test {

/// Tile indices (tx, ty) of a tilesX × tilesY grid in a shuffled order (fixed seed).
inline std::vector<std::pair<int, int>> shuffledTiles(int tilesX, int tilesY, unsigned seed) {
  std::vector<std::pair<int, int>> order;
  for (int ty = 0; ty < tilesY; ++ty)
    for (int tx = 0; tx < tilesX; ++tx) order.emplace_back(tx, ty);
  std::mt19937 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  return order;
}

/// A folder files cannot be created in: a read-only folder `dir`/ro, or /proc when permissions are
/// not enforced (running as root). The caller restores dir/ro's permissions when done.
inline std::filesystem::path unwritableFolder(const TempDir& dir) {
  namespace fs = std::filesystem;
  fs::create_directory(dir / "ro");
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
  std::FILE* probe = std::fopen((dir / "ro" / "probe").c_str(), "wb");
  if (!probe) return dir / "ro";
  std::fclose(probe);
  return "/proc";  // root: permissions are not enforced, /proc refuses new files
}

/// Writes dir/a.`ext` and dir/b.`ext` with write(path, seed) from the same seed and dir/c.`ext` from
/// seed + 1: a and b must be the same bytes, c other bytes (the tiles stored in another order) and,
/// when `read` is given (ImageF read(path)), the same pixels.
template <typename Write, typename Read>
void expectBytesFollowTheTileOrder(const TempDir& dir, const std::string& ext, unsigned seed, Write write, Read read) {
  write(dir / ("a." + ext), seed);
  write(dir / ("b." + ext), seed);
  EXPECT_EQ(readFile(dir / ("a." + ext)), readFile(dir / ("b." + ext)));
  write(dir / ("c." + ext), seed + 1);
  EXPECT_NE(readFile(dir / ("a." + ext)), readFile(dir / ("c." + ext)));
  if constexpr (!std::is_same_v<Read, std::nullptr_t>) {
    const auto a = read(dir / ("a." + ext)), c = read(dir / ("c." + ext));
    EXPECT_TRUE(std::equal(a.data(), a.data() + a.size(), c.data()));
  }
}

/// Writes every tile of a 3 × 2 grid but (skipTx, skipTy), in a shuffled order, through
/// writeTile(tx, ty); then commit() must fail naming `file`, "1 of 6 tiles" and the missing tile,
/// and leave `dir` empty.
template <typename WriteTile, typename Commit>
void expectAMissingTileFailsCommit(const TempDir& dir, const std::string& file, int skipTx, int skipTy,
                                   WriteTile writeTile, Commit commit) {
  for (auto [tx, ty] : shuffledTiles(3, 2, 5)) {
    if (tx == skipTx && ty == skipTy) continue;
    writeTile(tx, ty);
  }
  const std::string tile = "(" + std::to_string(skipTx) + ", " + std::to_string(skipTy) + ")";
  expectError([&] { commit(); }, Status::InvalidInput, {file, "1 of 6 tiles", tile});
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

/// The tile checks of a writer of 16-pixel tiles writing `file`: tile (badTx, badTy) is out of
/// range (the message names the file and the tile), a row stride `shortStride` below the tile's
/// `rowBytes` is refused, and a tile written twice is refused. writeTile(tx, ty, strideBytes).
template <typename WriteTile>
void expectTheTileChecks(const std::string& file, int badTx, int badTy, std::size_t rowBytes, std::size_t shortStride,
                         WriteTile writeTile) {
  const std::string tile = "(" + std::to_string(badTx) + ", " + std::to_string(badTy) + ")";
  expectError([&] { writeTile(badTx, badTy, rowBytes); }, Status::InvalidInput, {file, tile});
  expectError([&] { writeTile(0, 0, shortStride); }, Status::InvalidInput,
              {"row stride " + std::to_string(shortStride)});
  writeTile(0, 0, rowBytes);
  expectError([&] { writeTile(0, 0, rowBytes); }, Status::InvalidInput, {"written twice"});
}

/// start() makes a writer in `dir`, writes a tile and returns the writer (a pointer): while it lives
/// `dir` holds one (temporary) file, once it is destroyed without a commit none.
template <typename Start>
void expectDestructionWithoutCommitLeavesNoFile(const TempDir& dir, Start start) {
  namespace fs = std::filesystem;
  {
    const auto writer = start();
    EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

/// Reads part `part` of the multi-part EXR at `path` (its info into `info`) and expects `parts`
/// parts, this one named as a layer stack names it: layer_00, layer_01, ...
inline ImageF readLayerPart(const std::filesystem::path& path, int part, int parts, ExrInfo& info) {
  ImageF image = readExr(path, &info, part);
  EXPECT_EQ(info.parts, parts);
  EXPECT_EQ(info.name, "layer_0" + std::to_string(part));
  return image;
}

}  // namespace unfurl::test
