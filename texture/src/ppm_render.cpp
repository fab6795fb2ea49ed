// Rendering from a per-pixel map: the map read by bands of tile rows in the pipeline's serial stage,
// checked against the volume and normalized there, then copied into each tile's geometry.

#include "unfurl/texture/ppm_render.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "unfurl/core/error.hpp"

namespace unfurl::texture {

namespace fs = std::filesystem;

/// Rows [y0, y0 + rows) of the map, every value checked, normals of non-empty pixels unit length.
struct PpmTileSource::Band {
  int ty = 0;
  int y0 = 0;
  int rows = 0;
  std::vector<double> values;  // rows × width × 6
};

PpmTileSource::PpmTileSource(std::filesystem::path path, const Box3d& bounds, const PpmTileSourceOptions& options)
    : m_reader(std::move(path), options.read), m_bounds(bounds), m_options(options) {
  if (m_bounds.empty()) throw InvalidInputError(fileMessage(m_reader.path(), "render: the volume is empty"));
  if (options.tileSize < 1 || options.tileSize > kMaxTileSize) {
    throw InvalidInputError(fileMessage(m_reader.path(), "render: tile size " + std::to_string(options.tileSize) +
                                                             " is outside [1, " + std::to_string(kMaxTileSize) + "]"));
  }
  if (!(options.boundsSlack >= 0.0) || !std::isfinite(options.boundsSlack)) {
    throw InvalidInputError(fileMessage(m_reader.path(), "render: the bounds slack must be finite and >= 0"));
  }
  // The map's pixel grid at scale 1: pixel (x, y) has its centre at uv (x + 0.5, height − y − 0.5).
  m_grid.uvMin = {0.0, 0.0};
  m_grid.uvMax = {double(m_reader.width()), double(m_reader.height())};
  m_grid.scale = 1.0;
  m_grid.width = m_reader.width();
  m_grid.height = m_reader.height();
  m_grid.tileSize = options.tileSize;
  validateRasterGrid(m_grid);
}

PpmTileSource::~PpmTileSource() = default;

std::shared_ptr<const void> PpmTileSource::loadTile(int tx, int ty) {
  m_grid.tile(tx, ty);  // throws for a tile outside the grid
  if (!m_band || m_band->ty != ty) m_band = readBand(ty);
  std::shared_ptr<const void> band = m_band;
  if (tx == m_grid.tilesX() - 1) m_band.reset();  // the row's last tile: the band lives on in the tiles only
  return band;
}

std::shared_ptr<const PpmTileSource::Band> PpmTileSource::readBand(int ty) {
  const PixelRect rows = m_grid.tile(0, ty);
  const std::uint64_t bytes =
      std::uint64_t(m_grid.width) * std::uint64_t(rows.height) * sizeof(double) * std::uint64_t(kPpmValuesPerPixel);
  if (bytes > m_options.maxBandBytes) {
    throw OutOfMemoryError(fileMessage(path(), "a band of " + std::to_string(rows.height) + " rows of " +
                                                   std::to_string(m_grid.width) + " pixels takes " +
                                                   std::to_string(bytes) + " bytes, above the limit of " +
                                                   std::to_string(m_options.maxBandBytes) + ": use smaller tiles"));
  }
  auto band = std::make_shared<Band>();
  band->ty = ty;
  band->y0 = rows.y0;
  band->rows = rows.height;
  band->values.resize(std::size_t(bytes / sizeof(double)));
  m_nonUnitNormals += m_reader.readRows(rows.y0, rows.height, band->values.data());

  const Box3d& b = m_bounds;
  const double s = m_options.boundsSlack;
  for (int y = 0; y < rows.height; ++y) {
    for (int x = 0; x < m_grid.width; ++x) {
      double* v = band->values.data() +
                  (std::size_t(y) * std::size_t(m_grid.width) + std::size_t(x)) * std::size_t(kPpmValuesPerPixel);
      if (isEmptyPpmPixel(v)) continue;
      const bool inside = v[0] >= b.min.x - s && v[0] <= b.max.x + s && v[1] >= b.min.y - s && v[1] <= b.max.y + s &&
                          v[2] >= b.min.z - s && v[2] <= b.max.z + s;
      if (!inside) {
        char text[600];
        std::snprintf(text, sizeof text,
                      "pixel (%d, %d): the point (%.6g, %.6g, %.6g) lies outside the volume's index bounds "
                      "[%.0f, %.0f] x [%.0f, %.0f] x [%.0f, %.0f] (voxels, %g voxels slack): a map of another "
                      "volume, space or scale?",
                      x, rows.y0 + y, v[0], v[1], v[2], b.min.x, b.max.x, b.min.y, b.max.y, b.min.z, b.max.z, s);
        throw InvalidInputError(fileMessage(path(), text));
      }
      // hypot: no underflow or overflow for the tiny or huge (finite, not all zero) normals of a bad map.
      const double length = std::hypot(std::hypot(v[3], v[4]), v[5]);
      v[3] /= length;
      v[4] /= length;
      v[5] /= length;
    }
  }
  return band;
}

void PpmTileSource::fillTile(int tx, int ty, const void* loaded, TileGeometry& out) const {
  const PixelRect rect = m_grid.tile(tx, ty);
  const auto* band = static_cast<const Band*>(loaded);
  if (band == nullptr || band->y0 > rect.y0 || band->y0 + band->rows < rect.y0 + rect.height) {
    throw InternalError(fileMessage(path(), "render: tile (" + std::to_string(tx) + ", " + std::to_string(ty) +
                                                ") filled without its band of rows"));
  }
  out.tileX = tx;
  out.tileY = ty;
  out.rect = rect;
  out.coveredCount = 0;
  const std::size_t n = std::size_t(rect.width) * std::size_t(rect.height);
  out.covered.assign(n, 0);
  out.face.assign(n, -1);
  out.barycentric.assign(n, {0.0, 0.0, 0.0});
  out.point.assign(n, Vec3d{});
  out.normal.assign(n, Vec3d{});
  for (int y = 0; y < rect.height; ++y) {
    const double* row = band->values.data() + std::size_t(rect.y0 + y - band->y0) * std::size_t(m_grid.width) *
                                                  std::size_t(kPpmValuesPerPixel);
    for (int x = 0; x < rect.width; ++x) {
      const double* v = row + std::size_t(rect.x0 + x) * std::size_t(kPpmValuesPerPixel);
      if (isEmptyPpmPixel(v)) continue;
      const std::size_t i = out.index(x, y);
      out.covered[i] = 1;
      out.point[i] = {v[0], v[1], v[2]};
      out.normal[i] = {v[3], v[4], v[5]};
      ++out.coveredCount;
    }
  }
}

namespace {

// A map has its own pixel grid and no mesh: the options that need either are rejected.
void checkPpmOptions(const fs::path& ppm, const RenderOptions& options) {
  if (options.scale != 1.0) {
    throw InvalidInputError(fileMessage(ppm,
                                        "render: a per-pixel map is rendered on its own pixel grid: the scale "
                                        "must be 1, not " +
                                            std::to_string(options.scale)));
  }
  if (options.clampToNeighbours) {
    throw InvalidInputError(
        fileMessage(ppm, "render: clamping to the neighbouring wraps needs the segment's mesh, not a per-pixel map"));
  }
  if (options.flatNormals) {
    throw InvalidInputError(fileMessage(ppm, "render: a per-pixel map has no faces for flat normals"));
  }
}

PpmTileSource openSource(const volume::Volume& volume, const fs::path& ppm, const RenderOptions& options) {
  checkPpmOptions(ppm, options);
  PpmTileSourceOptions sourceOptions;
  sourceOptions.tileSize = options.tileSize;
  return PpmTileSource(ppm, volume.indexBounds(), sourceOptions);
}

RenderResult withWarnings(RenderResult result, const PpmTileSource& source) {
  result.normalizedNormals = source.nonUnitNormals();
  addPpmWarnings(result, source.path());
  return result;
}

RenderOutput withPpmMetadata(const RenderOutput& output, const fs::path& ppm) {
  RenderOutput out = output;
  out.metadata.values["unfurl:ppm"] = ppm.string();
  return out;
}

}  // namespace

void addPpmWarnings(RenderResult& result, const std::filesystem::path& ppm) {
  if (result.normalizedNormals > 0) {
    result.warnings.push_back(fileMessage(ppm, std::to_string(result.normalizedNormals) +
                                                   " non-empty pixels have a normal that is not unit "
                                                   "length; they were normalized"));
  }
  if (result.coveredPixels == 0) {
    result.warnings.push_back(fileMessage(ppm, "every pixel is empty (normal 0, 0, 0): the render is blank"));
  }
}

PpmBands ppmBands(const volume::Volume& volume, const std::filesystem::path& ppm, const RenderOptions& options,
                  const RenderOutput& output) {
  PpmBands bands;
  bands.grid = openSource(volume, ppm, options).grid();
  bands.output = withPpmMetadata(output, ppm);
  bands.render = [&volume, ppm](const RenderOptions& o, const TileSink& sink) {
    PpmTileSource source = openSource(volume, ppm, o);
    RenderResult r = renderTiles(volume, source, o, sink);
    r.normalizedNormals = source.nonUnitNormals();
    return r;
  };
  return bands;
}

RenderResult renderPpmTiles(const volume::Volume& volume, const std::filesystem::path& ppm,
                            const RenderOptions& options, const std::function<void(const RenderedTile&)>& sink) {
  PpmTileSource source = openSource(volume, ppm, options);
  return withWarnings(renderTiles(volume, source, options, sink), source);
}

RenderResult renderPpmToImage(const volume::Volume& volume, const std::filesystem::path& ppm,
                              const RenderOptions& options, const std::filesystem::path& path,
                              const RenderOutput& output) {
  PpmTileSource source = openSource(volume, ppm, options);
  return withWarnings(renderToImage(volume, source, options, path, withPpmMetadata(output, ppm)), source);
}

RenderResult renderPpmLayers(const volume::Volume& volume, const std::filesystem::path& ppm,
                             const RenderOptions& options, const std::filesystem::path& folder,
                             const RenderOutput& output) {
  PpmTileSource source = openSource(volume, ppm, options);
  return withWarnings(renderLayers(volume, source, options, folder, withPpmMetadata(output, ppm)), source);
}

}  // namespace unfurl::texture
