// C API: rendering a uv map from a volume, to a file (TIFF / EXR / layer stack) or a pixel region
// into caller buffers.

#include "unfurl/texture/render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "capi_handles.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/texture/raster.hpp"

using namespace unfurl;
using namespace unfurl::capi;

namespace {

texture::RenderMethod methodOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_RENDER_INTERSECTION: return texture::RenderMethod::Intersection;
    case UNFURL_RENDER_COMPOSITE: return texture::RenderMethod::Composite;
    case UNFURL_RENDER_LAYERS: return texture::RenderMethod::Layers;
    default: break;
  }
  badEnum(function, "method", value, "UNFURL_RENDER_INTERSECTION, _COMPOSITE, _LAYERS");
}

texture::Filter filterOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_FILTER_MAX: return texture::Filter::Max;
    case UNFURL_FILTER_MIN: return texture::Filter::Min;
    case UNFURL_FILTER_MEAN: return texture::Filter::Mean;
    case UNFURL_FILTER_MEDIAN: return texture::Filter::Median;
    case UNFURL_FILTER_TRIMMED_MEAN: return texture::Filter::TrimmedMean;
    case UNFURL_FILTER_INTEGRAL: return texture::Filter::Integral;
    default: break;
  }
  badEnum(function, "filter", value, "UNFURL_FILTER_MAX .. UNFURL_FILTER_INTEGRAL");
}

std::optional<TileSampleType> sampleTypeOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_SAMPLE_DEFAULT: return std::nullopt;
    case UNFURL_SAMPLE_UINT8: return TileSampleType::UInt8;
    case UNFURL_SAMPLE_UINT16: return TileSampleType::UInt16;
    case UNFURL_SAMPLE_FLOAT32: return TileSampleType::Float32;
    case UNFURL_SAMPLE_HALF: return TileSampleType::Float16;
    default: break;
  }
  badEnum(function, "sample_type", value, "UNFURL_SAMPLE_DEFAULT .. UNFURL_SAMPLE_HALF");
}

TiffCompression tiffCompressionOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_TIFF_NONE: return TiffCompression::None;
    case UNFURL_TIFF_LZW: return TiffCompression::Lzw;
    case UNFURL_TIFF_DEFLATE: return TiffCompression::Deflate;
    default: break;
  }
  badEnum(function, "tiff_compression", value, "UNFURL_TIFF_NONE, _LZW, _DEFLATE");
}

ExrCompression exrCompressionOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_EXR_NONE: return ExrCompression::None;
    case UNFURL_EXR_ZIP: return ExrCompression::Zip;
    case UNFURL_EXR_PIZ: return ExrCompression::Piz;
    default: break;
  }
  badEnum(function, "exr_compression", value, "UNFURL_EXR_NONE, _ZIP, _PIZ");
}

std::filesystem::path optionalPath(const char* path) {
  return path != nullptr ? std::filesystem::u8path(path) : std::filesystem::path();
}

}  // namespace

namespace unfurl::capi {

CoreRender coreRender(const unfurl_render_options_t* in, const unfurl_context& ctx, const char* fn) {
  unfurl_render_options_t d{};
  unfurl_render_options_init(&d, sizeof d);
  const unfurl_render_options_t o = readOptions(in, d, fn, "options");
  CoreRender c;
  texture::RenderOptions& r = c.options;
  r.method = methodOf(o.method, fn);
  r.filter = filterOf(o.filter, fn);
  r.radius = o.radius;
  r.interval = o.interval;
  r.layers = o.layers;
  r.direction = o.direction;
  r.offset = o.offset;
  r.interpolation = toInterpolation(o.interpolation, fn);
  r.tileSize = o.tile_size;
  r.scale = o.scale;
  r.flatNormals = flag(o.flat_normals, fn, "flat_normals");
  r.clampToNeighbours = flag(o.clamp_to_neighbours, fn, "clamp_to_neighbours");
  r.neighbourMargin = o.neighbour_margin;
  r.spacingMaxDistance = o.spacing_max_distance;
  if (o.neighbour_count > 0) notNull(o.neighbours, fn, "options.neighbours");
  for (std::size_t i = 0; i < o.neighbour_count; ++i) {
    const std::string what = "options.neighbours[" + std::to_string(i) + "]";
    c.neighbours.push_back(handle(o.neighbours[i], fn, what.c_str()).mesh);
  }
  for (const MeshPtr& m : c.neighbours) r.neighbours.push_back(m.get());
  r.progress = progressOf(ctx.callbacks());
  texture::RenderOutput& out = c.output;
  out.sampleType = sampleTypeOf(o.sample_type, fn);
  out.compression = tiffCompressionOf(o.tiff_compression, fn);
  out.exrCompression = exrCompressionOf(o.exr_compression, fn);
  out.lo = o.lo;
  out.hi = o.hi;
  out.previewPath = optionalPath(o.preview_path);
  out.maskPath = optionalPath(o.mask_path);
  out.spacingPath = optionalPath(o.spacing_path);
  out.spacingBackPath = optionalPath(o.spacing_back_path);
  out.zarrLevels = o.zarr_levels;
  return c;
}

void fillInfo(unfurl_render_info_t* info, int width, int height, const texture::RenderResult& r, const char* fn) {
  if (info == nullptr) return;
  unfurl_render_info_t i{};
  i.width = width;
  i.height = height;
  i.covered_pixels = r.coveredPixels;
  i.samples = r.samples;
  i.spacing_hits = r.spacingHits;
  i.spacing_back_hits = r.spacingBackHits;
  i.min_value = r.minValue;
  i.max_value = r.maxValue;
  i.seconds = r.seconds;
  writeResult(info, i, fn, "info");
}

}  // namespace unfurl::capi

namespace {

bool inside(const texture::PixelRect& r, int x, int y) {
  return x >= r.x0 && y >= r.y0 && x - r.x0 < r.width && y - r.y0 < r.height;
}

// The tiles of a full output grid that a region touches, as a grid of their own: tile (i, j) of this
// source is tile (tx0 + i, ty0 + j) of the full grid, rasterized by the full grid's rasterizer (so
// every pixel gets exactly the geometry, hence the value, of a render of the whole image), its
// pixels outside the region left uncovered (not sampled).
class RegionSource final : public texture::TileGeometrySource {
public:
  RegionSource(const texture::UvRasterizer& full, const texture::PixelRect& region) : m_full(full) {
    const texture::RasterGrid& g = full.grid();
    const int t = g.tileSize;
    m_tx0 = region.x0 / t;
    m_ty0 = region.y0 / t;
    const int tx1 = int((std::int64_t(region.x0) + region.width - 1) / t);
    const int ty1 = int((std::int64_t(region.y0) + region.height - 1) / t);
    m_grid = g;
    m_grid.width = int(std::min<std::int64_t>(g.width, std::int64_t(tx1 + 1) * t) - std::int64_t(m_tx0) * t);
    m_grid.height = int(std::min<std::int64_t>(g.height, std::int64_t(ty1 + 1) * t) - std::int64_t(m_ty0) * t);
    // The uv box of these pixels (half a pixel short of the far edge, so that ceil(extent · scale)
    // is the pixel count whatever the rounding).
    m_grid.uvMin.x = g.uvMin.x + double(m_tx0) * t / g.scale;
    m_grid.uvMax.y = g.uvMax.y - double(m_ty0) * t / g.scale;
    m_grid.uvMax.x = m_grid.uvMin.x + (m_grid.width - 0.5) / g.scale;
    m_grid.uvMin.y = m_grid.uvMax.y - (m_grid.height - 0.5) / g.scale;
    m_region = region;
    m_region.x0 -= m_tx0 * t;
    m_region.y0 -= m_ty0 * t;
  }

  const texture::RasterGrid& grid() const noexcept override { return m_grid; }
  /// The region in this source's pixel coordinates.
  const texture::PixelRect& region() const noexcept { return m_region; }

  void fillTile(int tx, int ty, const void* /*loaded*/, texture::TileGeometry& out) const override {
    m_full.rasterizeTile(m_tx0 + tx, m_ty0 + ty, out);
    out.tileX = tx;
    out.tileY = ty;
    out.rect.x0 -= m_tx0 * m_grid.tileSize;
    out.rect.y0 -= m_ty0 * m_grid.tileSize;
    for (int y = 0; y < out.rect.height; ++y) {
      for (int x = 0; x < out.rect.width; ++x) {
        const std::size_t i = out.index(x, y);
        if (!out.covered[i] || inside(m_region, out.rect.x0 + x, out.rect.y0 + y)) continue;
        out.covered[i] = 0;
        out.face[i] = -1;
        out.barycentric[i] = {0.0, 0.0, 0.0};
        out.point[i] = {};
        out.normal[i] = {};
        --out.coveredCount;
      }
    }
  }

private:
  const texture::UvRasterizer& m_full;
  texture::RasterGrid m_grid;
  texture::PixelRect m_region;
  int m_tx0 = 0, m_ty0 = 0;
};

// Copies the part of a rendered tile inside `region` (both in the same pixel coordinates) into the
// caller's planes (region width × height each) and mask; tracks coverage and the value range.
struct RegionCopy {
  texture::PixelRect region;
  int planes = 1;
  float* values = nullptr;
  std::uint8_t* mask = nullptr;
  std::uint64_t covered = 0;
  float minValue = std::numeric_limits<float>::infinity();
  float maxValue = -std::numeric_limits<float>::infinity();

  void add(const texture::RenderedTile& t) {
    const texture::PixelRect& r = t.rect;
    const int x0 = std::max(r.x0, region.x0), x1 = std::min(r.x0 + r.width, region.x0 + region.width);
    const int y0 = std::max(r.y0, region.y0), y1 = std::min(r.y0 + r.height, region.y0 + region.height);
    if (x0 >= x1 || y0 >= y1) return;
    const std::size_t tilePlane = std::size_t(r.width) * std::size_t(r.height);
    const std::size_t outPlane = std::size_t(region.width) * std::size_t(region.height);
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) {
        const std::size_t src = std::size_t(y - r.y0) * std::size_t(r.width) + std::size_t(x - r.x0);
        const std::size_t dst = std::size_t(y - region.y0) * std::size_t(region.width) + std::size_t(x - region.x0);
        const bool on = t.mask[src] != 0;
        if (mask != nullptr) mask[dst] = on ? 1 : 0;
        covered += on ? 1 : 0;
        for (int p = 0; p < planes; ++p) {
          const float v = t.values[std::size_t(p) * tilePlane + src];
          values[std::size_t(p) * outPlane + dst] = v;
          if (on) {
            minValue = std::min(minValue, v);
            maxValue = std::max(maxValue, v);
          }
        }
      }
    }
  }
};

}  // namespace

extern "C" {

unfurl_status_t unfurl_render_options_init(unfurl_render_options_t* options, size_t struct_size) {
  const texture::RenderOptions core;
  const texture::RenderOutput output;
  unfurl_render_options_t d{};
  d.method = UNFURL_RENDER_COMPOSITE;
  d.filter = UNFURL_FILTER_MAX;
  d.radius = core.radius;
  d.interval = core.interval;
  d.layers = core.layers;
  d.direction = core.direction;
  d.offset = core.offset;
  d.interpolation = UNFURL_INTERPOLATION_TRILINEAR;
  d.tile_size = core.tileSize;
  d.scale = core.scale;
  d.flat_normals = core.flatNormals ? 1 : 0;
  d.clamp_to_neighbours = core.clampToNeighbours ? 1 : 0;
  d.neighbour_margin = core.neighbourMargin;
  d.sample_type = UNFURL_SAMPLE_DEFAULT;
  d.tiff_compression = UNFURL_TIFF_DEFLATE;
  d.exr_compression = UNFURL_EXR_ZIP;
  d.lo = output.lo;
  d.hi = output.hi;
  d.spacing_max_distance = core.spacingMaxDistance;
  d.zarr_levels = output.zarrLevels;
  return initOptions(options, struct_size, d, "unfurl_render_options_init");
}

unfurl_status_t unfurl_render_get_grid(const unfurl_uvmap_t* uvmap, const unfurl_render_options_t* options,
                                       unfurl_render_grid_t* grid) {
  constexpr const char* fn = "unfurl_render_get_grid";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    notNull(grid, fn, "grid");
    const CoreRender c = coreRender(options, *u.ctx, fn);
    const texture::RasterGrid g = texture::makeRasterGrid(u.map, c.options.scale, c.options.tileSize);
    unfurl_render_grid_t r{};
    r.width = g.width;
    r.height = g.height;
    r.tile_size = g.tileSize;
    r.tiles_x = g.tilesX();
    r.tiles_y = g.tilesY();
    r.layers = c.options.method == texture::RenderMethod::Layers ? c.options.layers : 1;
    r.scale = g.scale;
    r.uv_min[0] = g.uvMin.x, r.uv_min[1] = g.uvMin.y;
    r.uv_max[0] = g.uvMax.x, r.uv_max[1] = g.uvMax.y;
    writeResult(grid, r, fn, "grid");
  });
}

unfurl_status_t unfurl_render_to_file(const unfurl_volume_t* volume, const unfurl_uvmap_t* uvmap,
                                      const unfurl_render_options_t* options, const char* path,
                                      unfurl_render_info_t* info) {
  constexpr const char* fn = "unfurl_render_to_file";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    const unfurl_volume& v = handle(volume, fn, "volume");
    notNull(path, fn, "path");
    CoreRender c = coreRender(options, *u.ctx, fn);
    const std::filesystem::path target = std::filesystem::u8path(path);
    texture::RenderResult r;
    u.ctx->run([&] {
      r = c.options.method == texture::RenderMethod::Layers
              ? texture::renderLayers(v.volume, *u.mesh, u.map, c.options, target, c.output)
              : texture::renderToImage(v.volume, *u.mesh, u.map, c.options, target, c.output);
    });
    for (const std::string& w : r.warnings) logMessage(*u.ctx, UNFURL_LOG_WARNING, w);
    fillInfo(info, r.grid.width, r.grid.height, r, fn);
  });
}

unfurl_status_t unfurl_render_region(const unfurl_volume_t* volume, const unfurl_uvmap_t* uvmap,
                                     const unfurl_render_options_t* options, const unfurl_region_t* region,
                                     float* values, size_t capacity, uint8_t* mask, unfurl_render_info_t* info) {
  constexpr const char* fn = "unfurl_render_region";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    const unfurl_volume& v = handle(volume, fn, "volume");
    CoreRender c = coreRender(options, *u.ctx, fn);
    texture::RenderOptions& ro = c.options;
    const texture::RasterGrid grid = texture::makeRasterGrid(u.map, ro.scale, ro.tileSize);
    texture::PixelRect rect{0, 0, grid.width, grid.height};
    if (region != nullptr) rect = {region->x0, region->y0, region->width, region->height};
    if (rect.width < 1 || rect.height < 1 || rect.x0 < 0 || rect.y0 < 0 ||
        std::int64_t(rect.x0) + rect.width > grid.width || std::int64_t(rect.y0) + rect.height > grid.height) {
      throw ArgumentError(std::string(fn) + ": region (" + std::to_string(rect.x0) + ", " + std::to_string(rect.y0) +
                          ") + " + std::to_string(rect.width) + " x " + std::to_string(rect.height) +
                          " is empty or not inside the " + std::to_string(grid.width) + " x " +
                          std::to_string(grid.height) + " pixel image");
    }
    const int planes = ro.method == texture::RenderMethod::Layers ? ro.layers : 1;
    if (planes < 1 || planes > 1000) throw InvalidInputError("render: layers must be in [1, 1000]");
    const std::size_t pixels = std::size_t(rect.width) * std::size_t(rect.height);
    if (pixels > std::numeric_limits<std::size_t>::max() / sizeof(float) / std::size_t(planes)) {
      throw ArgumentError(std::string(fn) + ": the region's " + std::to_string(pixels) + " pixels x " +
                          std::to_string(planes) + " planes do not fit in memory");
    }
    const std::size_t needed = pixels * std::size_t(planes);
    if (values == nullptr) throw ArgumentError(std::string(fn) + ": values is NULL");
    if (capacity < needed) {
      throw BufferTooSmallError(std::string(fn) + ": values holds " + std::to_string(capacity) + " floats, the " +
                                std::to_string(rect.width) + " x " + std::to_string(rect.height) + " region" +
                                (planes > 1 ? " of " + std::to_string(planes) + " layers" : std::string()) + " needs " +
                                std::to_string(needed));
    }
    RegionCopy copy;
    copy.planes = planes;
    copy.values = values;
    copy.mask = mask;
    texture::RenderResult r;
    u.ctx->run([&] {
      if (ro.clampToNeighbours) {
        // The rays need the whole segment: the mesh's own pipeline over every tile.
        copy.region = rect;
        r = texture::renderTiles(v.volume, *u.mesh, u.map, ro, [&](const texture::RenderedTile& t) { copy.add(t); });
      } else {
        texture::checkMeshInVolume(v.volume, *u.mesh);
        texture::RasterOptions raster;
        raster.flatNormals = ro.flatNormals;
        const texture::UvRasterizer full(*u.mesh, u.map, grid, raster);
        RegionSource source(full, rect);
        copy.region = source.region();
        r = texture::renderTiles(v.volume, source, ro, [&](const texture::RenderedTile& t) { copy.add(t); });
      }
    });
    for (const std::string& w : r.warnings) logMessage(*u.ctx, UNFURL_LOG_WARNING, w);
    r.coveredPixels = copy.covered;
    r.minValue = copy.covered > 0 ? copy.minValue : 0.0f;
    r.maxValue = copy.covered > 0 ? copy.maxValue : 0.0f;
    fillInfo(info, rect.width, rect.height, r, fn);
  });
}

}  // extern "C"
