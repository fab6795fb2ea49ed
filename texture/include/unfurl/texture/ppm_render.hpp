#pragma once
// Rendering from a Volume Cartographer per-pixel map (ppm.hpp) through the tile pipeline of
// render.hpp: the map's pixel grid is the output grid (scale 1 by construction, width × height of
// the map), every pixel with a non-empty normal is covered (face −1, no barycentrics). The map is
// streamed by bands of tile rows, never held whole.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>

#include "unfurl/core/math.hpp"
#include "unfurl/texture/ppm.hpp"
#include "unfurl/texture/raster.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/texture/render_units.hpp"

namespace unfurl::texture {

struct PpmTileSourceOptions {
  int tileSize = 256;  ///< output tile side (pixels): a band is tileSize rows of the map
  /// Voxels a point may lie outside the volume's index bounds (as for a mesh).
  double boundsSlack = 2.0;
  /// The most memory one band may take (width × tileSize × 48 B); a larger band throws
  /// OutOfMemoryError (use smaller tiles).
  std::uint64_t maxBandBytes = std::uint64_t(4) << 30;
  PpmReadOptions read;  ///< normalTolerance: what counts as a non-unit normal
};

/// A TileGeometrySource over a PPM file. loadTile() (the pipeline's serial stage) reads the band of
/// tileSize rows of its tile row once, at the band's first tile, checks it and serves every tile
/// of that row from it; a band lives until its last tile is rendered, so memory is
/// O(width × tileSize × 48 B) per band in flight. In a band, every non-empty pixel's point must lie
/// in `bounds` (± boundsSlack) and its normal is normalized (the ones not unit length within
/// read.normalTolerance are counted).
///
/// Not thread-safe apart from fillTile() (see TileGeometrySource).
class PpmTileSource : public TileGeometrySource {
public:
  /// Opens the map and reads its header (PpmReader). `bounds`: the volume's index bounds.
  /// \throw IoError (cannot open, truncated), InvalidInputError (bad header, empty bounds, bad tile
  ///        size), all naming the file.
  PpmTileSource(std::filesystem::path path, const Box3d& bounds, const PpmTileSourceOptions& options = {});
  ~PpmTileSource() override;

  const RasterGrid& grid() const noexcept override { return m_grid; }
  /// \throw InvalidInputError naming the file, the pixel (x, y) and the point for a point outside
  ///        the bounds, or a non-finite value; IoError on a read error; OutOfMemoryError.
  std::shared_ptr<const void> loadTile(int tx, int ty) override;
  void fillTile(int tx, int ty, const void* loaded, TileGeometry& out) const override;

  /// Non-empty pixels read so far whose normal was not unit length.
  std::uint64_t nonUnitNormals() const noexcept { return m_nonUnitNormals; }
  const std::filesystem::path& path() const noexcept { return m_reader.path(); }

private:
  struct Band;
  std::shared_ptr<const Band> readBand(int ty);

  PpmReader m_reader;
  Box3d m_bounds;
  PpmTileSourceOptions m_options;
  RasterGrid m_grid;
  std::shared_ptr<const Band> m_band;  // the band of the tile row being loaded
  std::uint64_t m_nonUnitNormals = 0;
};

/// renderTiles() from a PPM: every RenderOptions method and filter; options.scale must be 1 and
/// clampToNeighbours / flatNormals off (a map has neither a mesh nor faces). result.normalizedNormals
/// counts the renormalized normals, with a warning in result.warnings when there are any (and one
/// when every pixel is empty).
/// \throw InvalidInputError (bad options, a point outside the volume: naming the file and pixel),
///        IoError (truncated map), CancelledError.
RenderResult renderPpmTiles(const volume::Volume& volume, const std::filesystem::path& ppm,
                            const RenderOptions& options, const std::function<void(const RenderedTile&)>& sink);

/// renderToImage() from a PPM (the same TIFF, mask, preview and metadata, plus "unfurl:ppm"; written
/// under a temporary name: a failed or cancelled render leaves nothing).
RenderResult renderPpmToImage(const volume::Volume& volume, const std::filesystem::path& ppm,
                              const RenderOptions& options, const std::filesystem::path& path,
                              const RenderOutput& output = {});

/// renderLayers() from a PPM.
RenderResult renderPpmLayers(const volume::Volume& volume, const std::filesystem::path& ppm,
                             const RenderOptions& options, const std::filesystem::path& folder,
                             const RenderOutput& output = {});

/// A PPM's render cut into bands of tile rows (a distributed render, render_units.hpp): the output
/// grid, the output with the map's metadata (as renderPpmToImage writes it), and a renderer of
/// bands, each from its own PpmTileSource (result.normalizedNormals counts the band's; no warnings:
/// addPpmWarnings gives the whole render's). \throw what renderPpmTiles's checks throw.
struct PpmBands {
  RasterGrid grid;
  RenderOutput output;
  BandRenderer render;
};
PpmBands ppmBands(const volume::Volume& volume, const std::filesystem::path& ppm, const RenderOptions& options,
                  const RenderOutput& output = {});
/// The warnings renderPpmToImage gives a whole render's result: renormalized normals
/// (result.normalizedNormals), a blank render.
void addPpmWarnings(RenderResult& result, const std::filesystem::path& ppm);

}  // namespace unfurl::texture
