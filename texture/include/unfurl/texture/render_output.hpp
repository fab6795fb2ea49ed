#pragma once
// The output stage of renderToImage, for renderers of other tile layouts (the merge's composite),
// so every output goes through one writer (texture/src/render_output.cpp), and the option checks
// and sample offsets every renderer shares.
#include <filesystem>
#include <functional>
#include <vector>

#include "unfurl/texture/render.hpp"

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

/// The render option checks. \throw InvalidInputError naming the option.
void validateRenderOptions(const RenderOptions& options);

/// Offsets along the normal (voxels, options.offset included) of the samples of one pixel, from
/// −normal to +normal: one for intersection, `layers` for a layer stack, the composite's window.
std::vector<double> sampleOffsets(const RenderOptions& options);

}  // namespace unfurl::texture
