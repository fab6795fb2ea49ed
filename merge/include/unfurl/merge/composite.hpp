#pragma once
// Rendering merged segments into one canvas, streamed by tiles (the merge's composite).
//
// Every source is a segment's mesh with its canvas uv (MergedSegment::canvasUv). The canvas grid
// covers [canvasMin, canvasMax] at options.scale (the render convention of raster.hpp); each tile
// rasterizes every source whose canvas box meets it, renders its covered pixels (PointRenderer:
// the RenderOptions' method and filter along the interpolated normal) and combines them:
// - Feather (default): per pixel each source's distance d to its own boundary (geodesic along mesh
//   edges, interpolated); with D the largest, source i weighs max(0, d_i − (D − featherWidth)),
//   so the seam (equal distances) gets a linear ramp featherWidth wide and elsewhere the deeper
//   source alone; featherWidth 0 picks the deepest source (ties: the lowest index).
// - LowerStretch: the source whose face under the pixel has the lower Sander L2 stretch in its
//   canvas map (ties: the lowest index).
// The source image (8-bit TIFF, optional) holds per pixel 1 + the index of the source that weighs
// most (0: none), so a scholar can see which segment each pixel came from.
//
// Memory: O(tiles in flight × sources meeting a tile); nothing the size of the canvas.
// Deterministic: the same bytes for any thread count.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/tiled_image.hpp"
#include "unfurl/segment/mesh.hpp"
#include "unfurl/texture/raster.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/texture/render_output.hpp"

namespace unfurl::merge {

enum class CompositeMode { Feather, LowerStretch };
const char* compositeModeName(CompositeMode mode) noexcept;
/// "feather" or "stretch". \throw InvalidInputError otherwise.
CompositeMode parseCompositeMode(const std::string& name);

struct CompositeSource {
  const segment::Mesh* mesh = nullptr;  ///< faces oriented as flattened; must outlive the call
  std::vector<Vec2d> canvasUv;          ///< per vertex, canvas units (voxels)
};

struct CompositeOptions {
  CompositeMode mode = CompositeMode::Feather;
  double featherWidth = 4.0;  ///< voxels: width of the blend across the seam (Feather)
  /// Also write the source image here (8-bit tiled TIFF: 0 none, k = source k − 1); empty: none.
  std::filesystem::path sourceImagePath;
};

struct CompositeResult {
  texture::RenderResult render;
  std::vector<std::uint64_t> pixelsFrom;  ///< per source, the pixels it weighs most in
};

/// The composite's canvas, prepared once (every source's rasterizer and scores), rendered by tile
/// rows: for renderComposite and for renderers that cut the canvas into bands (a distributed
/// render). Thread safety: renderTiles may run concurrently from several threads.
class CompositeCanvas {
public:
  /// `volume` and `sources` (and their meshes) must outlive the canvas. \throw as renderComposite
  /// for bad sources, options or an empty canvas.
  CompositeCanvas(const volume::Volume& volume, const std::vector<CompositeSource>& sources, Vec2d canvasMin,
                  Vec2d canvasMax, const texture::RenderOptions& options, const CompositeOptions& composite);
  ~CompositeCanvas();
  CompositeCanvas(const CompositeCanvas&) = delete;
  CompositeCanvas& operator=(const CompositeCanvas&) = delete;

  const texture::RasterGrid& grid() const noexcept;
  /// Renders the tiles of rows [options.tileRow0, options.tileRow1) (RenderOptions; tileRow1 < 0:
  /// to the last row), in row-major order, to `sink`; each tile's `label` is its source plane.
  /// `options` must be the constructor's apart from the band and progress. pixelsFrom (may be
  /// null): per source, the pixels it weighs most in, added to. \throw InvalidInputError for a band
  /// outside the rows; CancelledError.
  texture::RenderResult renderTiles(const texture::RenderOptions& options, const texture::TileSink& sink,
                                    std::vector<std::uint64_t>* pixelsFrom = nullptr) const;

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

/// The source image's TIFF options (8-bit, the canvas's tiles, what its values mean).
TiledTiffOptions sourceImageOptions(int tileSize);

/// Renders the sources into `path` (TIFF or EXR by extension, with output's mask and preview; no
/// spacing maps, no layers, no neighbour clamping). RenderedTile::geometry is null in the observer.
/// \throw InvalidInputError for no or more than 254 sources, a null mesh, a uv count that differs
/// from the vertex count, a mesh outside the volume, an empty canvas, bad options; IoError;
/// CancelledError (nothing is left).
CompositeResult renderComposite(const volume::Volume& volume, const std::vector<CompositeSource>& sources,
                                Vec2d canvasMin, Vec2d canvasMax, const texture::RenderOptions& options,
                                const CompositeOptions& composite, const std::filesystem::path& path,
                                const texture::RenderOutput& output = {});

}  // namespace unfurl::merge
