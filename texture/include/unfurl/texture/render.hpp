#pragma once
// Rendering a flattened segment: for every output pixel, the volume sampled along the surface
// normal at the pixel's 3D point, reduced by a filter. Tiles stream through a TBB pipeline
// (rasterize → sample → filter → hand to a serial sink, in tile order) with a bounded number of
// tiles in flight, so memory does not grow with the output size.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "unfurl/core/progress.hpp"
#include "unfurl/core/tiled_image.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/mesh.hpp"
#include "unfurl/texture/filters.hpp"
#include "unfurl/texture/raster.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::texture {

enum class RenderMethod {
  Intersection,  ///< the volume at the surface point only
  Composite,     ///< samples along the normal within ±radius, reduced by `filter`
  Layers,        ///< `layers` samples along the normal, `interval` apart and centred, kept apart
};
/// "intersection", "composite", "layers". \throw InvalidInputError naming the accepted values.
RenderMethod parseRenderMethod(const std::string& name);
const char* renderMethodName(RenderMethod method) noexcept;

struct RenderOptions {
  RenderMethod method = RenderMethod::Composite;
  Filter filter = Filter::Max;
  IntegralOptions integral;  ///< for Filter::Integral
  double radius = 8.0;       ///< voxels along the normal on each sampled side (VC's -r)
  double interval = 1.0;     ///< spacing of the samples (voxels, VC's -i)
  int layers = 65;           ///< RenderMethod::Layers: the Vesuvius convention, ±32 voxels at step 1
  int direction = 0;         ///< 0: both sides; +1: only along +normal (recto side); −1: only along −normal
  /// Shifts every sample (and the intersection point) this many voxels along +normal: the window
  /// centred on the ink when the segment runs a known distance from it (e.g. a sheet's mid-surface).
  double offset = 0.0;
  volume::Interpolation interpolation = volume::Interpolation::Trilinear;
  double scale = 1.0;        ///< output pixels per voxel
  int tileSize = 256;        ///< output tile side (pixels; a multiple of 16 for TIFF output)
  bool flatNormals = false;  ///< face normals instead of interpolated vertex normals
  /// Stop the samples before the next surface along ±normal (the neighbouring wrap), `margin`
  /// voxels short of it, using Embree rays against the segment itself and `neighbours`.
  bool clampToNeighbours = false;
  double neighbourMargin = 1.0;
  /// Other surfaces the normal rays see (clampToNeighbours, traceSpacing), e.g. the segments of the
  /// neighbouring wraps; the segment itself is always in the scene. Index space like the mesh; not
  /// owned (they must outlive the call); null entries are an error.
  std::vector<const segment::Mesh*> neighbours;
  /// Trace the sheet spacing: RenderedTile::spacing / spacingBack per pixel (renderToImage and
  /// renderLayers set it when RenderOutput asks for a spacing map). Off: no rays, no cost.
  bool traceSpacing = false;
  double spacingMaxDistance = 256.0;  ///< reach of the spacing rays (voxels); farther surfaces are misses
  int tilesInFlight = 0;              ///< 0: 2 × the TBB concurrency
  /// renderTiles only: render just the band of tile rows [tileRow0, tileRow1) of the same grid
  /// (tileRow1 < 0: to the last row), e.g. one work unit of a distributed render. The band's tiles
  /// are bit-identical to the same tiles of a whole render (every pixel is computed on its own);
  /// the sink sees only them, in row-major order, and RenderResult counts only them (progress runs
  /// over the band). An image writer needs every tile: renderToImage / renderLayers refuse a band.
  /// \throw InvalidInputError for a band outside the grid's rows (both named).
  int tileRow0 = 0;
  int tileRow1 = -1;
  Progress progress;  ///< stage "render", per finished tile
};

/// One finished tile: `values` and `mask` (1 = covered) are rect.width × rect.height, row-major
/// (for RenderMethod::Layers, `layerCount` such planes one after the other, −normal first).
/// Uncovered pixels have value 0.
struct RenderedTile {
  int tileX = 0, tileY = 0;
  PixelRect rect;
  const float* values = nullptr;
  const std::uint8_t* mask = nullptr;
  const TileGeometry* geometry = nullptr;  ///< the tile's per-pixel face, barycentrics, point, normal
  int layerCount = 1;
  /// With RenderOptions::traceSpacing (else nullptr), one plane each: the distance (voxels) from the
  /// pixel's surface point (before RenderOptions::offset) along +normal (`spacing`) and −normal
  /// (`spacingBack`) to the next surface of the scene, the segment or a neighbour. NaN where the
  /// ray misses within spacingMaxDistance (past a neighbour's edge, the outermost wrap) and on
  /// uncovered pixels. Hits closer than SurfaceTracerOptions::selfOffset (0.25) are not seen.
  const float* spacing = nullptr;
  const float* spacingBack = nullptr;
  /// A renderer's own 8-bit plane per pixel, or nullptr: the merge composite's source of each pixel
  /// (0: none, k: source k − 1). Carried through a distributed render's tile messages.
  const std::uint8_t* label = nullptr;
};

struct RenderResult {
  RasterGrid grid;
  std::uint64_t coveredPixels = 0;
  std::uint64_t samples = 0;
  float minValue = 0.0f, maxValue = 0.0f;  ///< over covered pixels
  /// With RenderOptions::traceSpacing: covered pixels whose +normal / −normal ray hit a surface.
  std::uint64_t spacingHits = 0, spacingBackHits = 0;
  double seconds = 0.0;
  /// Per-pixel map input: non-empty pixels whose normal was not unit length (renormalized).
  std::uint64_t normalizedNormals = 0;
  std::vector<std::string> warnings;  ///< things the caller should tell the user (each names its file)
};

/// The check every render of a mesh makes first: the mesh must lie in the volume's index bounds
/// (2 voxels of slack) and its faces must not be far below a voxel (mean area ≥ 1e-3 voxel²): a mesh
/// in another space or unit is an error, not an empty image. \throw InvalidInputError naming both.
void checkMeshInVolume(const volume::Volume& volume, const segment::Mesh& mesh);

/// Renders every tile and hands each, in row-major tile order, to `sink` (called from one thread
/// at a time). Deterministic: the same inputs give the same values whatever the thread count.
/// \throw InvalidInputError for bad options (naming them) or a mesh outside the volume's bounds;
/// CancelledError (the sink then sees no further tiles).
RenderResult renderTiles(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                         const RenderOptions& options, const std::function<void(const RenderedTile&)>& sink);

/// The same pipeline with the per-tile geometry from `source` (its grid is the output grid; e.g. a
/// UvRasterizer, or the PpmTileSource of ppm_render.hpp). The source checks its own points against
/// the volume. options.scale, options.flatNormals and options.tileSize are the source's business
/// (not used here); options.clampToNeighbours needs a mesh and is rejected.
/// \throw InvalidInputError for bad options; what the source throws; CancelledError.
RenderResult renderTiles(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& options,
                         const std::function<void(const RenderedTile&)>& sink);

/// The value a render gives at one surface point: the options' samples along `normal` (unit) from
/// `point` (index space), filtered as RenderMethod::Composite / Intersection do (no neighbour
/// clamping). For measuring renders at scattered points (e.g. the merge's image agreement) and for
/// renderers of other layouts. Not thread-safe: it holds a Sampler and buffers (one per thread).
class PointRenderer {
public:
  /// \throw InvalidInputError for bad options or RenderMethod::Layers.
  PointRenderer(const volume::Volume& volume, const RenderOptions& options);
  float operator()(const Vec3d& point, const Vec3d& normal);
  std::size_t samplesPerPoint() const noexcept { return m_offsets.size(); }

private:
  RenderOptions m_options;
  std::vector<double> m_offsets;
  volume::Sampler m_sampler;
  std::vector<float> m_buffer, m_scratch;
};

/// The image formats of the outputs, from a path's extension (any case): .tif / .tiff → Tiff
/// (tiled BigTIFF when needed), .exr → Exr (tiled OpenEXR), .zarr → Zarr (an OME-Zarr v2 store:
/// one 2-D array, or for renderLayers one layers × H × W array, chunks 128 × 128 pixels (all
/// layers in a chunk), Blosc zstd; the render's metadata in .zattrs under "unfurl").
enum class ImageFormat { Tiff, Exr, Zarr };
/// \throw InvalidInputError naming the path and the accepted extensions.
ImageFormat imageFormatOf(const std::filesystem::path& path);

/// Where and how renderToImage / renderLayers write.
struct RenderOutput {
  /// Sample type of the rendered values. Unset: UInt16 for TIFF and Zarr, Float16 (half) for EXR.
  /// TIFF and Zarr take UInt8, UInt16 or Float32, EXR Float16 or Float32; another type is an InvalidInputError naming
  /// the output path and the sample type.
  std::optional<TileSampleType> sampleType;
  TiffCompression compression = TiffCompression::Deflate;  ///< for TIFF outputs (image, mask, spacing)
  ExrCompression exrCompression = ExrCompression::Zip;     ///< for EXR outputs (image, layers, spacing)
  /// Value range mapped linearly onto the integer types (TIFF and Zarr uint8 / uint16 only; float32 and EXR
  /// store the raw values): [lo, hi] → [0, max], clamped. Default (lo = hi = 0): [0, 65535] when
  /// the volume came from 8/16-bit integer data (16-bit output keeps its values), else the
  /// volume's recorded [min, max], else [0, 1].
  double lo = 0.0, hi = 0.0;
  ImageMetadata metadata;  ///< extra key/values; render options and version are added
  /// Also write an 8-bit PNG preview here (empty: none; renderLayers: of the centre layer): the
  /// render reduced by an integer factor (mean of each block) so its longer side is at most
  /// previewMaxSide, stretched to its own 0.5–99.5 % range. Memory: the preview only.
  std::filesystem::path previewPath;
  int previewMaxSide = 2048;
  /// Also write the validity mask (8-bit tiled TIFF, 255 = covered) here (empty: none). TIFF only.
  std::filesystem::path maskPath;
  /// Also write the sheet-spacing maps here (empty: none; each sets RenderOptions::traceSpacing):
  /// RenderedTile::spacing (+normal) and spacingBack (−normal) as float32 in voxels, NaN where the
  /// ray misses or the pixel is not covered; a tiled TIFF or EXR by the extension.
  std::filesystem::path spacingPath;
  std::filesystem::path spacingBackPath;
  /// Called with every tile as it is written (e.g. to compare it with a ground truth).
  std::function<void(const RenderedTile&)> observer;
  /// A .zarr image or layer stack: pyramid levels including the full resolution (1–16), each the
  /// 2 × 2 mean of the level above (volume::ZarrImageOptions::levels). Other formats: must be 1.
  int zarrLevels = 1;
};

/// Renders into one image, a tiled TIFF or a tiled EXR chosen by imageFormatOf(path) (EXR holds
/// the raw float values, rounded to half for Float16; uncovered pixels are 0), with the outputs'
/// extras (mask, spacing maps, preview). Every file is written under a temporary name and renamed
/// when the render is complete: a failed or cancelled render leaves nothing. Metadata (method,
/// options, voxel size, volume, version, extra key/values) in TIFF tags / EXR attributes.
/// \throw InvalidInputError for an unknown extension, a sample type the format does not take, two
/// outputs naming the same file, bad options; IoError; CancelledError.
RenderResult renderToImage(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                           const RenderOptions& options, const std::filesystem::path& path,
                           const RenderOutput& output = {});
/// The same from a TileGeometrySource (see renderTiles); its grid's tile size must be options.tileSize.
RenderResult renderToImage(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& options,
                           const std::filesystem::path& path, const RenderOutput& output = {});

/// Renders RenderMethod::Layers (options.method is taken as Layers) into `target`:
/// - a path ending in .exr (any case): one multi-part EXR file, one tiled part per layer named
///   "layer_00" … (three digits above 100 layers), −normal first, each with its offset along the
///   normal in the string attribute "unfurl:layer_offset" (voxels);
/// - anything else but .tif / .tiff (an InvalidInputError): a folder (created if missing) of tiled
///   TIFFs 00.tif … NN.tif (the same digits), each with "unfurl:layer_offset" in its metadata.
/// The mask, spacing maps and preview (of the centre layer) as for renderToImage. Every file under
/// a temporary name, renamed when all are complete.
RenderResult renderLayers(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                          const RenderOptions& options, const std::filesystem::path& target,
                          const RenderOutput& output = {});
/// The same from a TileGeometrySource (see renderToImage).
RenderResult renderLayers(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& options,
                          const std::filesystem::path& target, const RenderOutput& output = {});

}  // namespace unfurl::texture
