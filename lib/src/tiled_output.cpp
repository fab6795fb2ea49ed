#include "tiled_output.hpp"

#include <system_error>

#include "unfurl/core/error.hpp"
#include "unfurl/core/version.hpp"

namespace unfurl::detail {
void checkTiledLayout(const std::filesystem::path& path, std::int64_t width, std::int64_t height, int tileSize,
                      int channels) {
  constexpr std::int64_t kMaxSide = (std::int64_t(1) << 31) - 1;
  if (width < 1 || height < 1 || width > kMaxSide || height > kMaxSide) {
    throw InvalidInputError(fileMessage(path, "image size " + std::to_string(width) + " x " + std::to_string(height) +
                                                  " is out of range (each side 1 to 2^31 - 1)"));
  }
  if (tileSize < 16 || tileSize > 4096 || tileSize % 16 != 0) {
    throw InvalidInputError(
        fileMessage(path, "tile size " + std::to_string(tileSize) + " must be a multiple of 16 from 16 to 4096"));
  }
  if (channels != 1) {
    throw InvalidInputError(
        fileMessage(path, "tiled images have 1 channel, " + std::to_string(channels) + " were asked for"));
  }
  if (width > kMaxTiledPixels / height) {
    throw InvalidInputError(fileMessage(path, "image size " + std::to_string(width) + " x " + std::to_string(height) +
                                                  " exceeds the limit of 2^38 pixels"));
  }
  const std::int64_t tiles = ((width + tileSize - 1) / tileSize) * ((height + tileSize - 1) / tileSize);
  if (tiles > kMaxTiles) {
    throw InvalidInputError(fileMessage(path, std::to_string(tiles) + " tiles of " + std::to_string(tileSize) +
                                                  " px exceed the limit of 2^24 tiles: use larger tiles"));
  }
}

void TileTracker::mark(const std::filesystem::path& path, int tx, int ty, std::string_view context) {
  if (tx < 0 || ty < 0 || tx >= m_tilesX || ty >= m_tilesY) {
    throw InvalidInputError(fileMessage(path, std::string(context) + "tile (" + std::to_string(tx) + ", " +
                                                  std::to_string(ty) + ") is outside the " + std::to_string(m_tilesX) +
                                                  " x " + std::to_string(m_tilesY) + " tile grid"));
  }
  auto bit = m_done[std::size_t(ty) * std::size_t(m_tilesX) + std::size_t(tx)];
  if (bit) {
    throw InvalidInputError(fileMessage(path, std::string(context) + "tile (" + std::to_string(tx) + ", " +
                                                  std::to_string(ty) + ") was written twice"));
  }
  bit = true;
  ++m_written;
}

void TileTracker::checkComplete(const std::filesystem::path& path, std::string_view context) const {
  if (m_written == m_done.size()) return;
  std::size_t first = 0;
  while (m_done[first]) ++first;
  throw InvalidInputError(fileMessage(
      path, std::string(context) + std::to_string(m_done.size() - m_written) + " of " + std::to_string(m_done.size()) +
                " tiles were never written (first missing: (" + std::to_string(first % std::size_t(m_tilesX)) + ", " +
                std::to_string(first / std::size_t(m_tilesX)) + "))"));
}

std::string softwareName() { return std::string("unfurl ") + versionString(); }

}  // namespace unfurl::detail
