// The tile pipeline: serial tile order (+ the geometry source's serial loading) → parallel geometry
// + sample + filter → serial sink.

#include "unfurl/texture/render.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "unfurl/core/error.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/texture/surface_tracer.hpp"

namespace unfurl::texture {

RenderMethod parseRenderMethod(const std::string& name) {
  if (name == "intersection") return RenderMethod::Intersection;
  if (name == "composite") return RenderMethod::Composite;
  if (name == "layers") return RenderMethod::Layers;
  throw InvalidInputError("unknown render method '" + name + "' (use intersection, composite or layers)");
}

const char* renderMethodName(RenderMethod method) noexcept {
  switch (method) {
    case RenderMethod::Intersection: return "intersection";
    case RenderMethod::Composite: return "composite";
    case RenderMethod::Layers: return "layers";
  }
  return "unknown";
}

namespace {

void validate(const RenderOptions& o) {
  auto bad = [](const std::string& what) { throw InvalidInputError("render: " + what); };
  if (!(o.radius >= 0.0) || !std::isfinite(o.radius)) bad("radius must be finite and >= 0");
  if (!(o.interval > 0.0) || !std::isfinite(o.interval)) bad("interval must be positive");
  if (o.direction < -1 || o.direction > 1) bad("direction must be -1, 0 or 1");
  if (!std::isfinite(o.offset) || std::abs(o.offset) > 4096.0) bad("offset must be finite, within ±4096 voxels");
  if (o.radius / o.interval > 4096.0) bad("radius / interval exceeds 4096 samples per side");
  if (!(o.neighbourMargin >= 0.0)) bad("neighbour margin must be >= 0");
  if (o.tilesInFlight < 0) bad("tilesInFlight must be >= 0");
  if (o.method == RenderMethod::Layers && (o.layers < 1 || o.layers > 1000)) bad("layers must be in [1, 1000]");
}

// Offsets along the normal of the samples of one pixel, from −normal to +normal.
std::vector<double> sampleOffsets(const RenderOptions& o) {
  std::vector<double> t;
  if (o.method == RenderMethod::Intersection) {
    t.push_back(0.0);
  } else if (o.method == RenderMethod::Layers) {
    for (int k = 0; k < o.layers; ++k) t.push_back((k - (o.layers - 1) / 2.0) * o.interval);
  } else {
    const int steps = int(std::floor(o.radius / o.interval + 1e-9));
    for (int k = o.direction > 0 ? 0 : -steps; k <= (o.direction < 0 ? 0 : steps); ++k) t.push_back(k * o.interval);
  }
  for (double& x : t) x += o.offset;
  return t;
}

// The mesh must lie in the volume (index space): a segment 100× off or in another space gives an
// error, not an empty image.
void checkInside(const volume::Volume& volume, const segment::Mesh& mesh) {
  const Box3d vb = volume.indexBounds();
  Box3d mb;
  for (const Vec3d& p : mesh.positions) mb.add(p);
  if (vb.empty()) throw InvalidInputError("render: the volume is empty");
  const double slack = 2.0;
  const bool inside = mb.min.x >= vb.min.x - slack && mb.min.y >= vb.min.y - slack && mb.min.z >= vb.min.z - slack &&
                      mb.max.x <= vb.max.x + slack && mb.max.y <= vb.max.y + slack && mb.max.z <= vb.max.z + slack;
  if (!inside) {
    char text[400];
    std::snprintf(text, sizeof text,
                  "render: the mesh [%.1f, %.1f] x [%.1f, %.1f] x [%.1f, %.1f] lies outside the volume's index "
                  "bounds [%.0f, %.0f] x [%.0f, %.0f] x [%.0f, %.0f] (voxels): a mesh in another space or scale?",
                  mb.min.x, mb.max.x, mb.min.y, mb.max.y, mb.min.z, mb.max.z, vb.min.x, vb.max.x, vb.min.y, vb.max.y,
                  vb.min.z, vb.max.z);
    throw InvalidInputError(text);
  }
}

// One tile's worth of buffers, reused by the pipeline's tokens.
struct TileWork {
  int tx = 0, ty = 0;
  std::shared_ptr<const void> loaded;  // what the geometry source loaded for the tile (serial stage)
  TileGeometry geometry;
  std::vector<float> values;
  std::vector<std::uint8_t> mask;
  std::uint64_t samples = 0;
  float minValue = std::numeric_limits<float>::infinity(), maxValue = -std::numeric_limits<float>::infinity();
};

struct PixelKernel {
  const RenderOptions& options;
  const std::vector<double>& offsets;
  const SurfaceTracer* tracer;

  void run(volume::Sampler& sampler, TileWork& w, std::vector<float>& buffer, std::vector<float>& scratch) const {
    const TileGeometry& g = w.geometry;
    const std::size_t n = g.covered.size();
    const bool layers = options.method == RenderMethod::Layers;
    w.values.assign(layers ? n * offsets.size() : n, 0.0f);
    w.mask.assign(n, 0);
    w.samples = 0;
    w.minValue = std::numeric_limits<float>::infinity();
    w.maxValue = -w.minValue;
    for (std::size_t i = 0; i < n; ++i) {
      if (!g.covered[i]) continue;
      const Vec3d p = g.point[i], nrm = g.normal[i];
      // The offsets are evenly spaced: the samples of a pixel are one Sampler::sampleLine run.
      const Vec3d step = nrm * options.interval;
      if (layers) {  // every offset its own plane, no filter
        buffer.resize(offsets.size());
        sampler.sampleLine(p + nrm * offsets.front(), step, int(offsets.size()), buffer.data());
        for (std::size_t k = 0; k < offsets.size(); ++k) {
          w.values[k * n + i] = buffer[k];
          w.minValue = std::min(w.minValue, buffer[k]);
          w.maxValue = std::max(w.maxValue, buffer[k]);
        }
        w.mask[i] = 1;
        w.samples += offsets.size();
        continue;
      }
      // The sampled offsets, clamped to stay inside the sheet when asked.
      std::size_t first = 0, last = offsets.size();  // [first, last)
      if (tracer != nullptr && nrm != Vec3d{}) {
        const double reach =
            std::max(std::abs(offsets.front()), std::abs(offsets.back())) + options.neighbourMargin + 1.0;
        const RayHit up = tracer->trace(p, nrm, reach), down = tracer->trace(p, -nrm, reach);
        if (down.surface >= 0) {
          const double lo = -(down.distance - options.neighbourMargin);
          first = std::size_t(std::lower_bound(offsets.begin(), offsets.end(), lo) - offsets.begin());
        }
        if (up.surface >= 0) {
          const double hi = up.distance - options.neighbourMargin;
          last = std::size_t(std::upper_bound(offsets.begin(), offsets.end(), hi) - offsets.begin());
        }
      }
      std::size_t count = last > first ? last - first : 0;
      buffer.resize(std::max<std::size_t>(1, count));
      if (count > 0) sampler.sampleLine(p + nrm * offsets[first], step, int(count), buffer.data());
      if (count == 0) buffer[count++] = sampler.sampleIndex(p);
      scratch.resize(count);
      const float v = applyFilter(options.filter, buffer.data(), count, scratch.data(), options.integral);
      w.values[i] = v;
      w.mask[i] = 1;
      w.samples += count;
      w.minValue = std::min(w.minValue, v);
      w.maxValue = std::max(w.maxValue, v);
    }
  }
};

// A source's tile must have every per-pixel array at the tile's size.
void checkTileGeometry(const RasterGrid& grid, int tx, int ty, const TileGeometry& g) {
  const PixelRect rect = grid.tile(tx, ty);
  const std::size_t n = std::size_t(rect.width) * std::size_t(rect.height);
  if (g.rect.x0 != rect.x0 || g.rect.y0 != rect.y0 || g.rect.width != rect.width || g.rect.height != rect.height ||
      g.covered.size() != n || g.face.size() != n || g.barycentric.size() != n || g.point.size() != n ||
      g.normal.size() != n) {
    throw InternalError("render: the geometry source filled tile (" + std::to_string(tx) + ", " + std::to_string(ty) +
                        ") with arrays or a rectangle that do not match the grid's tile");
  }
}

// The pipeline over the tiles of source.grid(): serial tile order and source.loadTile → parallel
// source.fillTile, sampling and filtering → serial sink. `options` are validated.
RenderResult runPipeline(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& options,
                         const SurfaceTracer* tracer, std::chrono::steady_clock::time_point t0,
                         const std::function<void(const RenderedTile&)>& sink) {
  RenderResult result;
  result.grid = source.grid();
  const std::vector<double> offsets = sampleOffsets(options);
  const PixelKernel kernel{options, offsets, tracer};

  const int tilesX = result.grid.tilesX(), tilesY = result.grid.tilesY();
  const long long tileCount = (long long)tilesX * tilesY;
  const int inFlight =
      options.tilesInFlight > 0 ? options.tilesInFlight : std::max(2, 2 * tbb::this_task_arena::max_concurrency());
  // Reusable token buffers: a pool as large as the number of tiles in flight.
  std::vector<std::unique_ptr<TileWork>> pool(std::size_t(inFlight) + 1);
  for (auto& w : pool) w = std::make_unique<TileWork>();
  struct ThreadState {
    volume::Sampler sampler;
    std::vector<float> buffer, scratch;
  };
  tbb::enumerable_thread_specific<std::unique_ptr<ThreadState>> states;

  long long next = 0, done = 0;
  float minValue = std::numeric_limits<float>::infinity(), maxValue = -minValue;
  tbb::parallel_pipeline(
      std::size_t(inFlight),
      tbb::make_filter<void, TileWork*>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) -> TileWork* {
        if (next >= tileCount || options.progress.cancelled()) {
          fc.stop();
          return nullptr;
        }
        TileWork* w = pool[std::size_t(next % (long long)pool.size())].get();
        w->tx = int(next % tilesX);
        w->ty = int(next / tilesX);
        w->loaded = source.loadTile(w->tx, w->ty);
        ++next;
        return w;
      }) & tbb::make_filter<TileWork*, TileWork*>(tbb::filter_mode::parallel, [&](TileWork* w) {
        auto& state = states.local();
        if (!state) {
          state = std::make_unique<ThreadState>(ThreadState{volume.sampler(options.interpolation), {}, {}});
        }
        source.fillTile(w->tx, w->ty, w->loaded.get(), w->geometry);
        checkTileGeometry(result.grid, w->tx, w->ty, w->geometry);
        kernel.run(state->sampler, *w, state->buffer, state->scratch);
        return w;
      }) & tbb::make_filter<TileWork*, void>(tbb::filter_mode::serial_in_order, [&](TileWork* w) {
        sink({w->tx, w->ty, w->geometry.rect, w->values.data(), w->mask.data(), &w->geometry,
              options.method == RenderMethod::Layers ? int(offsets.size()) : 1});
        w->loaded.reset();  // a band of a file, say: freed once its last tile is done
        result.coveredPixels += w->geometry.coveredCount;
        result.samples += w->samples;
        minValue = std::min(minValue, w->minValue);
        maxValue = std::max(maxValue, w->maxValue);
        ++done;
        options.progress.report(double(done) / double(tileCount), "render");
      }));
  options.progress.check();
  if (result.coveredPixels > 0) {
    result.minValue = minValue;
    result.maxValue = maxValue;
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace

RenderResult renderTiles(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                         const RenderOptions& options, const std::function<void(const RenderedTile&)>& sink) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(options);
  checkInside(volume, mesh);
  RasterOptions rasterOptions;
  rasterOptions.flatNormals = options.flatNormals;
  UvRasterizer rasterizer(mesh, map, makeRasterGrid(map, options.scale, options.tileSize), rasterOptions);
  std::optional<SurfaceTracer> tracer;
  if (options.clampToNeighbours) tracer.emplace(std::vector<const segment::Mesh*>{&mesh});
  return runPipeline(volume, rasterizer, options, tracer ? &*tracer : nullptr, t0, sink);
}

RenderResult renderTiles(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& options,
                         const std::function<void(const RenderedTile&)>& sink) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(options);
  if (options.clampToNeighbours) {
    throw InvalidInputError(
        "render: clamping to the neighbouring wraps needs the segment's mesh (not available for "
        "this input)");
  }
  validateRasterGrid(source.grid());
  return runPipeline(volume, source, options, nullptr, t0, sink);
}

namespace {

// How float values become the output's samples: [lo, hi] → [0, maxOut], clamped (integers only).
struct SampleEncoding {
  TileSampleType type = TileSampleType::UInt16;
  double lo = 0.0, hi = 1.0, maxOut = 65535.0, gain = 0.0;
  std::vector<std::uint8_t> bytes;

  // The tile's samples in the output type; valid until the next call.
  const void* encode(const float* values, std::size_t n) {
    if (type == TileSampleType::Float32) return values;
    bytes.resize(n * (type == TileSampleType::UInt16 ? 2 : 1));
    for (std::size_t i = 0; i < n; ++i) {
      const double v = std::lround(std::clamp((double(values[i]) - lo) * gain, 0.0, maxOut));
      if (type == TileSampleType::UInt16) {
        reinterpret_cast<std::uint16_t*>(bytes.data())[i] = std::uint16_t(v);
      } else {
        bytes[i] = std::uint8_t(v);
      }
    }
    return bytes.data();
  }
  std::size_t sampleSize() const {
    return type == TileSampleType::Float32 ? 4 : (type == TileSampleType::UInt16 ? 2 : 1);
  }
};

SampleEncoding encodingFor(const volume::Volume& volume, const TiffOutput& output) {
  if (output.sampleType == TileSampleType::Float16) {
    throw InvalidInputError("render: TIFF output takes uint8, uint16 or float32 samples");
  }
  SampleEncoding e;
  e.type = output.sampleType;
  e.lo = output.lo;
  e.hi = output.hi;
  if (e.lo == e.hi) {
    const auto& info = volume.info();
    const std::string& d = info.sourceDtype;
    if (d == "uint8" || d == "uint16" || d == "int8" || d == "int16") {
      e.lo = 0.0;
      e.hi = (output.sampleType == TileSampleType::UInt8 && (d == "uint8" || d == "int8")) ? 255.0 : 65535.0;
    } else if (info.stats && info.stats->max > info.stats->min) {
      e.lo = info.stats->min;
      e.hi = info.stats->max;
    } else {
      e.lo = 0.0;
      e.hi = 1.0;
    }
  }
  e.maxOut = output.sampleType == TileSampleType::UInt8 ? 255.0 : 65535.0;
  e.gain = e.hi > e.lo ? e.maxOut / (e.hi - e.lo) : 0.0;
  return e;
}

TiledTiffOptions tiffOptionsFor(const volume::Volume& volume, const RenderOptions& options, const TiffOutput& output,
                                const SampleEncoding& e) {
  TiledTiffOptions tiff;
  tiff.tileSize = options.tileSize;
  tiff.sampleType = output.sampleType;
  tiff.compression = output.compression;
  tiff.metadata = output.metadata;
  auto& m = tiff.metadata.values;
  m["unfurl:method"] = renderMethodName(options.method);
  m["unfurl:filter"] = filterName(options.filter);
  m["unfurl:radius"] = std::to_string(options.radius);
  m["unfurl:interval"] = std::to_string(options.interval);
  m["unfurl:direction"] = std::to_string(options.direction);
  m["unfurl:offset"] = std::to_string(options.offset);
  m["unfurl:interpolation"] = volume::interpolationName(options.interpolation);
  m["unfurl:scale"] = std::to_string(options.scale);
  m["unfurl:voxel_size_um"] = std::to_string(volume.info().voxelSizeUm);
  m["unfurl:value_range"] = std::to_string(e.lo) + " " + std::to_string(e.hi);
  m["unfurl:volume"] = volume.info().path.string();
  return tiff;
}

// Runs a render (renderTiles over some geometry) with the given tile sink.
using TileSink = std::function<void(const RenderedTile&)>;
using TileRenderer = std::function<RenderResult(const TileSink&)>;

// renderToTiff over the tiles of `grid` that `render` produces.
RenderResult renderGridToTiff(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                              const std::filesystem::path& path, const TiffOutput& output, const TileRenderer& render) {
  SampleEncoding encoding = encodingFor(volume, output);
  const TiledTiffOptions tiff = tiffOptionsFor(volume, options, output, encoding);
  TiledTiffWriter writer(path, grid.width, grid.height, tiff);
  // The validity mask (255 = covered) as a second tiled TIFF, streamed the same way.
  std::optional<TiledTiffWriter> maskWriter;
  if (!output.maskPath.empty()) {
    TiledTiffOptions maskOptions = tiff;
    maskOptions.sampleType = TileSampleType::UInt8;
    maskOptions.compression = TiffCompression::Deflate;
    maskWriter.emplace(output.maskPath, grid.width, grid.height, maskOptions);
  }
  std::vector<std::uint8_t> maskBytes;

  // The preview: block means at an integer reduction factor.
  const int factor = output.previewPath.empty()
                         ? 1
                         : std::max(1, (std::max(grid.width, grid.height) + std::max(1, output.previewMaxSide) - 1) /
                                           std::max(1, output.previewMaxSide));
  const int pw = (grid.width + factor - 1) / factor, ph = (grid.height + factor - 1) / factor;
  std::vector<double> previewSum(output.previewPath.empty() ? 0 : std::size_t(pw) * std::size_t(ph));
  std::vector<std::uint32_t> previewCount(previewSum.size());

  const RenderResult result = render([&](const RenderedTile& t) {
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    if (!previewSum.empty()) {
      for (int y = 0; y < t.rect.height; ++y) {
        for (int x = 0; x < t.rect.width; ++x) {
          const std::size_t i = std::size_t(y) * std::size_t(t.rect.width) + std::size_t(x);
          if (!t.mask[i]) continue;
          const std::size_t j =
              std::size_t((t.rect.y0 + y) / factor) * std::size_t(pw) + std::size_t((t.rect.x0 + x) / factor);
          previewSum[j] += t.values[i];
          ++previewCount[j];
        }
      }
    }
    if (output.observer) output.observer(t);
    if (maskWriter) {
      maskBytes.resize(n);
      for (std::size_t i = 0; i < n; ++i) maskBytes[i] = t.mask[i] ? 255 : 0;
      maskWriter->writeTile(t.tileX, t.tileY, maskBytes.data(), std::size_t(t.rect.width));
    }
    writer.writeTile(t.tileX, t.tileY, encoding.encode(t.values, n), std::size_t(t.rect.width) * encoding.sampleSize());
  });
  writer.commit();
  if (maskWriter) maskWriter->commit();
  if (!previewSum.empty()) {
    std::vector<float> covered;
    for (std::size_t j = 0; j < previewSum.size(); ++j) {
      if (previewCount[j] > 0) covered.push_back(float(previewSum[j] / previewCount[j]));
    }
    float plo = 0.0f, phi = 1.0f;
    if (!covered.empty()) {
      std::vector<float> sorted = covered;
      std::sort(sorted.begin(), sorted.end());
      plo = sorted[std::size_t(0.005 * double(sorted.size() - 1))];
      phi = sorted[std::size_t(0.995 * double(sorted.size() - 1))];
    }
    Image8 preview(pw, ph, 1, 0);
    for (std::size_t j = 0; j < previewSum.size(); ++j) {
      if (previewCount[j] == 0) continue;
      const double v = (previewSum[j] / previewCount[j] - plo) / std::max(1e-30, double(phi - plo));
      preview.data()[j] = std::uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
    }
    writePng(output.previewPath, preview, {{"unfurl:preview_factor", std::to_string(factor)}});
  }
  return result;
}

// renderLayersToTiff over the tiles of `grid` that `render` produces (with options.method Layers).
RenderResult renderGridLayersToTiff(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                                    const std::filesystem::path& folder, const TiffOutput& output,
                                    const TileRenderer& render) {
  validate(options);
  SampleEncoding encoding = encodingFor(volume, output);
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec) throw IoError(fileMessage(folder, "cannot create the layer folder: " + ec.message()));
  const std::vector<double> offsets = sampleOffsets(options);
  std::vector<std::unique_ptr<TiledTiffWriter>> writers;
  const int digits = options.layers > 100 ? 3 : 2;
  for (std::size_t k = 0; k < offsets.size(); ++k) {
    TiledTiffOptions tiff = tiffOptionsFor(volume, options, output, encoding);
    tiff.metadata.values["unfurl:layer_offset"] = std::to_string(offsets[k]);
    char name[32];
    std::snprintf(name, sizeof name, "%0*zu.tif", digits, k);
    writers.push_back(std::make_unique<TiledTiffWriter>(folder / name, grid.width, grid.height, tiff));
  }
  const RenderResult result = render([&](const RenderedTile& t) {
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    if (output.observer) output.observer(t);
    for (std::size_t k = 0; k < writers.size(); ++k) {
      writers[k]->writeTile(t.tileX, t.tileY, encoding.encode(t.values + k * n, n),
                            std::size_t(t.rect.width) * encoding.sampleSize());
    }
  });
  for (auto& w : writers) w->commit();
  return result;
}

// A source's grid is cut into the TIFF's tiles: the two tile sizes must agree.
void checkSourceTiles(const TileGeometrySource& source, const RenderOptions& options) {
  if (source.grid().tileSize != options.tileSize) {
    throw InvalidInputError("render: the geometry source's tiles are " + std::to_string(source.grid().tileSize) +
                            " px, the options' " + std::to_string(options.tileSize) + " px");
  }
}

}  // namespace

RenderResult renderToTiff(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                          const RenderOptions& options, const std::filesystem::path& path, const TiffOutput& output) {
  return renderGridToTiff(volume, makeRasterGrid(map, options.scale, options.tileSize), options, path, output,
                          [&](const TileSink& sink) { return renderTiles(volume, mesh, map, options, sink); });
}

RenderResult renderToTiff(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& options,
                          const std::filesystem::path& path, const TiffOutput& output) {
  checkSourceTiles(source, options);
  return renderGridToTiff(volume, source.grid(), options, path, output,
                          [&](const TileSink& sink) { return renderTiles(volume, source, options, sink); });
}

RenderResult renderLayersToTiff(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                                const RenderOptions& layerOptions, const std::filesystem::path& folder,
                                const TiffOutput& output) {
  RenderOptions options = layerOptions;
  options.method = RenderMethod::Layers;
  return renderGridLayersToTiff(volume, makeRasterGrid(map, options.scale, options.tileSize), options, folder, output,
                                [&](const TileSink& sink) { return renderTiles(volume, mesh, map, options, sink); });
}

RenderResult renderLayersToTiff(const volume::Volume& volume, TileGeometrySource& source,
                                const RenderOptions& layerOptions, const std::filesystem::path& folder,
                                const TiffOutput& output) {
  RenderOptions options = layerOptions;
  options.method = RenderMethod::Layers;
  checkSourceTiles(source, options);
  return renderGridLayersToTiff(volume, source.grid(), options, folder, output,
                                [&](const TileSink& sink) { return renderTiles(volume, source, options, sink); });
}

}  // namespace unfurl::texture
