#pragma once
// Shared by the tiled TIFF and EXR writers: size checks and the record of written tiles.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "unfurl/core/tiled_image.hpp"

namespace unfurl::detail {

/// Checks sizes and the tile size against the limits in tiled_image.hpp.
/// \throw InvalidInputError naming the file and the problem.
void checkTiledLayout(const std::filesystem::path& path, std::int64_t width, std::int64_t height, int tileSize,
                      int channels);

/// Which tiles have been written; counts the missing ones.
class TileTracker {
public:
  TileTracker(int tilesX, int tilesY) : m_tilesX(tilesX), m_tilesY(tilesY), m_done(std::size_t(tilesX) * tilesY) {}
  int tilesX() const noexcept { return m_tilesX; }
  int tilesY() const noexcept { return m_tilesY; }
  /// Marks a tile written. \throw InvalidInputError for a tile out of range or written twice;
  /// `context` (e.g. "part 'layer_03': ") goes between the path and the problem.
  void mark(const std::filesystem::path& path, int tx, int ty, std::string_view context = {});
  /// \throw InvalidInputError "<n> of <total> tiles were never written (first missing: (tx, ty))".
  void checkComplete(const std::filesystem::path& path, std::string_view context = {}) const;

private:
  int m_tilesX, m_tilesY;
  std::size_t m_written = 0;
  std::vector<bool> m_done;
};

/// "unfurl <version>".
std::string softwareName();

}  // namespace unfurl::detail
