#pragma once
// The output stage of renderToImage, for renderers of other tile layouts (the merge's composite),
// so every output goes through one writer (texture/src/render_output.cpp), and the option checks
// and sample offsets every renderer shares.
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "unfurl/texture/render.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::texture {

/// Runs a render over some geometry, handing each tile (row-major order, one thread at a time) to
/// the sink.
using TileSink = std::function<void(const RenderedTile&)>;
using TileRenderer = std::function<RenderResult(const TileSink&)>;

/// renderToImage's output stage over the tiles of `grid` that `render` produces: the image (TIFF or
/// EXR by extension), mask, spacing maps (when the tiles carry them) and preview, all under
/// temporary names renamed when complete. `options` are validated; options.traceSpacing must be set
/// when `output` asks for spacing maps.
RenderResult renderGridToImage(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                               const std::filesystem::path& path, const RenderOutput& output,
                               const TileRenderer& render);

/// renderLayers's output stage over the tiles of `grid` that `render` produces (a folder of TIFFs,
/// one multi-part EXR or one .zarr store by `target`), with the mask, spacing maps and preview.
/// options.method must be Layers and options.traceSpacing set when `output` asks for spacing maps.
RenderResult renderGridLayers(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                              const std::filesystem::path& target, const RenderOutput& output,
                              const TileRenderer& render);

/// The main output of a distributed render when it is a .zarr store (renderToImage's image, or
/// with options.method Layers renderLayers' stack): every process writes the chunks of its own
/// bands of tile rows (RenderOptions::tileRow0 / tileRow1) into one shared partial store, encoded
/// exactly as renderToImage / renderLayers encode them, so the store, once published with
/// volume::publishZarrStore, has their bytes. A band must hold whole 128-pixel chunk rows (the last
/// may end at the image's edge). `options` as renderGridToImage / renderGridLayers take them. Not
/// thread-safe (the tiles of renderTiles' sink come one at a time).
class ZarrBandWriter {
public:
  /// create: this process (one, before the others attach) makes `partial` and its metadata,
  /// keeping chunks already there (a resumed run). \throw InvalidInputError (not .zarr, bad
  /// options, a sample type Zarr does not take); IoError (target exists, partial missing).
  ZarrBandWriter(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                 const std::filesystem::path& target, const RenderOutput& output, const std::filesystem::path& partial,
                 bool create);
  ~ZarrBandWriter();
  ZarrBandWriter(const ZarrBandWriter&) = delete;
  ZarrBandWriter& operator=(const ZarrBandWriter&) = delete;
  /// Encodes the tile into its chunks; a chunk is written (temporary name, rename) once complete.
  void add(const RenderedTile& tile);
  /// After a band: what this writer wrote so far. \throw InvalidInputError if a chunk was left
  /// partly written (a band not aligned to the chunk rows).
  volume::ZarrWriteResult finishBand();

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

/// The render option checks. \throw InvalidInputError naming the option.
void validateRenderOptions(const RenderOptions& options);

/// Offsets along the normal (voxels, options.offset included) of the samples of one pixel, from
/// −normal to +normal: one for intersection, `layers` for a layer stack, the composite's window.
std::vector<double> sampleOffsets(const RenderOptions& options);

}  // namespace unfurl::texture
