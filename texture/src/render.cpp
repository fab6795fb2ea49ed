// The tile pipeline: serial tile order (+ the geometry source's serial loading) → parallel geometry
// + sample + filter → serial sink.

#include "unfurl/texture/render.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "render_grid.hpp"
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
  if (!(o.spacingMaxDistance > 0.0) || o.spacingMaxDistance > 1e6) bad("spacingMaxDistance must be in (0, 1e6] voxels");
  for (const segment::Mesh* m : o.neighbours) {
    if (m == nullptr) bad("a neighbour surface is null");
  }
}

// The surfaces the normal rays see: the segment (surface 0), then the neighbours.
std::vector<const segment::Mesh*> rayScene(const segment::Mesh& mesh, const RenderOptions& o) {
  std::vector<const segment::Mesh*> scene{&mesh};
  scene.insert(scene.end(), o.neighbours.begin(), o.neighbours.end());
  return scene;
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

/// Below this mean face area (voxels²) a mesh is taken to be in another unit than the volume.
constexpr double kMinMeanFaceArea = 1e-3;

}  // namespace

void checkMeshInVolume(const volume::Volume& volume, const segment::Mesh& mesh) {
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
  // Inside the bounds but far too small: a mesh in millimetres (or µm) against a volume in voxels
  // squeezes into a corner. Scroll segments have faces of a few voxels² (VC: 1–200).
  double area = 0.0;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) area += segment::faceArea(mesh, f);
  const double meanFaceArea = mesh.faceCount() > 0 ? area / double(mesh.faceCount()) : 0.0;
  if (mesh.faceCount() > 0 && meanFaceArea < kMinMeanFaceArea) {
    char text[300];
    std::snprintf(text, sizeof text,
                  "render: the mesh's faces average %.3g voxels² (%zu faces over %.3g voxels²), far below a voxel: a "
                  "mesh in another unit (mm, um) than the volume's voxels?",
                  meanFaceArea, mesh.faceCount(), area);
    throw InvalidInputError(text);
  }
}

namespace {

// One tile's worth of buffers, reused by the pipeline's tokens.
struct TileWork {
  int tx = 0, ty = 0;
  std::shared_ptr<const void> loaded;  // what the geometry source loaded for the tile (serial stage)
  TileGeometry geometry;
  std::vector<float> values;
  std::vector<std::uint8_t> mask;
  std::vector<float> spacing, spacingBack;  // with traceSpacing
  std::uint64_t samples = 0, spacingHits = 0, spacingBackHits = 0;
  float minValue = std::numeric_limits<float>::infinity(), maxValue = -std::numeric_limits<float>::infinity();
};

// The rays along ±normal from a pixel's surface point, traced once for the clamping and the spacing
// maps (a longer reach finds the same closest hits, so the clamping does not change with it).
struct NormalRays {
  RayHit up, down;  // misses when there is no tracer
};

struct PixelKernel {
  const RenderOptions& options;
  const std::vector<double>& offsets;
  const SurfaceTracer* tracer;  // with clampToNeighbours or traceSpacing

  double rayReach() const {
    double reach = 0.0;
    if (options.clampToNeighbours) {
      reach = std::max(std::abs(offsets.front()), std::abs(offsets.back())) + options.neighbourMargin + 1.0;
    }
    return options.traceSpacing ? std::max(reach, options.spacingMaxDistance) : reach;
  }

  NormalRays traceRays(const Vec3d& p, const Vec3d& nrm) const {
    NormalRays rays;
    if (tracer == nullptr || nrm == Vec3d{}) return rays;
    const double reach = rayReach();
    rays.up = tracer->trace(p, nrm, reach);
    rays.down = tracer->trace(p, -nrm, reach);
    return rays;
  }

  // The spacing planes of pixel i (NaN on a miss).
  static void recordSpacing(TileWork& w, std::size_t i, const NormalRays& rays) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    w.spacing[i] = rays.up.surface >= 0 ? rays.up.distance : nan;
    w.spacingBack[i] = rays.down.surface >= 0 ? rays.down.distance : nan;
    w.spacingHits += rays.up.surface >= 0;
    w.spacingBackHits += rays.down.surface >= 0;
  }

  void run(volume::Sampler& sampler, TileWork& w, std::vector<float>& buffer, std::vector<float>& scratch) const {
    const TileGeometry& g = w.geometry;
    const std::size_t n = g.covered.size();
    const bool layers = options.method == RenderMethod::Layers;
    w.values.assign(layers ? n * offsets.size() : n, 0.0f);
    w.mask.assign(n, 0);
    w.samples = w.spacingHits = w.spacingBackHits = 0;
    if (options.traceSpacing) {
      w.spacing.assign(n, std::numeric_limits<float>::quiet_NaN());
      w.spacingBack.assign(n, std::numeric_limits<float>::quiet_NaN());
    }
    w.minValue = std::numeric_limits<float>::infinity();
    w.maxValue = -w.minValue;
    for (std::size_t i = 0; i < n; ++i) {
      if (!g.covered[i]) continue;
      const Vec3d p = g.point[i], nrm = g.normal[i];
      // The offsets are evenly spaced: the samples of a pixel are one Sampler::sampleLine run.
      const Vec3d step = nrm * options.interval;
      const bool needRays = options.traceSpacing || (options.clampToNeighbours && !layers);
      const NormalRays rays = needRays ? traceRays(p, nrm) : NormalRays{};
      if (options.traceSpacing) recordSpacing(w, i, rays);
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
      if (options.clampToNeighbours) {
        if (rays.down.surface >= 0) {
          const double lo = -(rays.down.distance - options.neighbourMargin);
          first = std::size_t(std::lower_bound(offsets.begin(), offsets.end(), lo) - offsets.begin());
        }
        if (rays.up.surface >= 0) {
          const double hi = rays.up.distance - options.neighbourMargin;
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

// A zarr-backed volume: fetch the chunks a tile's samples need in one batch before sampling it (a
// remote store runs the batch's transfers in parallel; tiles in flight overlap their fetches).
// The box: every covered pixel's point ± its normal times the first and last offset.
void prefetchTile(const volume::Volume& volume, const TileGeometry& g, const std::vector<double>& offsets) {
  if (volume.info().format != "zarr" || offsets.empty()) return;
  Box3d box;
  for (std::size_t i = 0; i < g.covered.size(); ++i) {
    if (!g.covered[i]) continue;
    box.add(g.point[i] + g.normal[i] * offsets.front());
    box.add(g.point[i] + g.normal[i] * offsets.back());
  }
  volume::prefetch(volume, box);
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
        prefetchTile(volume, w->geometry, offsets);
        kernel.run(state->sampler, *w, state->buffer, state->scratch);
        return w;
      }) & tbb::make_filter<TileWork*, void>(tbb::filter_mode::serial_in_order, [&](TileWork* w) {
        sink({w->tx, w->ty, w->geometry.rect, w->values.data(), w->mask.data(), &w->geometry,
              options.method == RenderMethod::Layers ? int(offsets.size()) : 1,
              options.traceSpacing ? w->spacing.data() : nullptr,
              options.traceSpacing ? w->spacingBack.data() : nullptr});
        w->loaded.reset();  // a band of a file, say: freed once its last tile is done
        result.coveredPixels += w->geometry.coveredCount;
        result.samples += w->samples;
        result.spacingHits += w->spacingHits;
        result.spacingBackHits += w->spacingBackHits;
        minValue = std::min(minValue, w->minValue);
        maxValue = std::max(maxValue, w->maxValue);
        ++done;
        // "render 12/40 tiles, 8.5 tiles/s": what a progress bar shows.
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        char stage[80];
        std::snprintf(stage, sizeof stage, "render %lld/%lld tiles, %.1f tiles/s", done, tileCount,
                      elapsed > 0.0 ? double(done) / elapsed : 0.0);
        options.progress.report(double(done) / double(tileCount), stage);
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
  checkMeshInVolume(volume, mesh);
  RasterOptions rasterOptions;
  rasterOptions.flatNormals = options.flatNormals;
  UvRasterizer rasterizer(mesh, map, makeRasterGrid(map, options.scale, options.tileSize), rasterOptions);
  std::optional<SurfaceTracer> tracer;
  if (options.clampToNeighbours || options.traceSpacing) tracer.emplace(rayScene(mesh, options));
  return runPipeline(volume, rasterizer, options, tracer ? &*tracer : nullptr, t0, sink);
}

RenderResult renderTiles(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& options,
                         const std::function<void(const RenderedTile&)>& sink) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(options);
  if (options.clampToNeighbours || options.traceSpacing) {
    throw InvalidInputError(
        "render: clamping to the neighbouring wraps and spacing maps need the segment's mesh (not available for "
        "this input)");
  }
  validateRasterGrid(source.grid());
  return runPipeline(volume, source, options, nullptr, t0, sink);
}

PointRenderer::PointRenderer(const volume::Volume& volume, const RenderOptions& options)
    : m_options(options), m_sampler(volume.sampler(options.interpolation)) {
  validate(options);
  if (options.method == RenderMethod::Layers) {
    throw InvalidInputError("render: a point renderer gives one value per point (composite or intersection)");
  }
  m_offsets = sampleOffsets(options);
  m_buffer.resize(m_offsets.size());
  m_scratch.resize(m_offsets.size());
}

float PointRenderer::operator()(const Vec3d& point, const Vec3d& normal) {
  m_sampler.sampleLine(point + normal * m_offsets.front(), normal * m_options.interval, int(m_offsets.size()),
                       m_buffer.data());
  return applyFilter(m_options.filter, m_buffer.data(), m_buffer.size(), m_scratch.data(), m_options.integral);
}

namespace {

namespace fs = std::filesystem;

std::string lowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

const char* sampleTypeName(TileSampleType type) {
  switch (type) {
    case TileSampleType::UInt8: return "uint8";
    case TileSampleType::UInt16: return "uint16";
    case TileSampleType::Float32: return "float32";
    case TileSampleType::Float16: return "half";
  }
  return "unknown";
}

// The sample type of the rendered values in `format`: RenderOutput::sampleType's rule.
TileSampleType valueSampleType(ImageFormat format, const RenderOutput& output, const fs::path& path) {
  if (!output.sampleType) return format == ImageFormat::Exr ? TileSampleType::Float16 : TileSampleType::UInt16;
  const TileSampleType type = *output.sampleType;
  if (format == ImageFormat::Exr && type != TileSampleType::Float16 && type != TileSampleType::Float32) {
    throw InvalidInputError(fileMessage(path, std::string("render: the sample type ") + sampleTypeName(type) +
                                                  " is not one EXR stores (half or float32)"));
  }
  if (format == ImageFormat::Tiff && type == TileSampleType::Float16) {
    throw InvalidInputError(fileMessage(path,
                                        "render: the sample type half is not one TIFF stores (uint8, "
                                        "uint16 or float32; half is for EXR)"));
  }
  return type;
}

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

SampleEncoding encodingFor(const volume::Volume& volume, TileSampleType type, const RenderOutput& output) {
  SampleEncoding e;
  e.type = type;
  e.lo = output.lo;
  e.hi = output.hi;
  if (e.lo == e.hi) {
    const auto& info = volume.info();
    const std::string& d = info.sourceDtype;
    if (d == "uint8" || d == "uint16" || d == "int8" || d == "int16") {
      e.lo = 0.0;
      e.hi = (type == TileSampleType::UInt8 && (d == "uint8" || d == "int8")) ? 255.0 : 65535.0;
    } else if (info.stats && info.stats->max > info.stats->min) {
      e.lo = info.stats->min;
      e.hi = info.stats->max;
    } else {
      e.lo = 0.0;
      e.hi = 1.0;
    }
  }
  e.maxOut = type == TileSampleType::UInt8 ? 255.0 : 65535.0;
  e.gain = e.hi > e.lo ? e.maxOut / (e.hi - e.lo) : 0.0;
  return e;
}

// The metadata every output of a render carries.
ImageMetadata renderMetadata(const volume::Volume& volume, const RenderOptions& options, const RenderOutput& output) {
  ImageMetadata metadata = output.metadata;
  auto& m = metadata.values;
  m["unfurl:method"] = renderMethodName(options.method);
  m["unfurl:filter"] = filterName(options.filter);
  m["unfurl:radius"] = std::to_string(options.radius);
  m["unfurl:interval"] = std::to_string(options.interval);
  m["unfurl:direction"] = std::to_string(options.direction);
  m["unfurl:offset"] = std::to_string(options.offset);
  m["unfurl:interpolation"] = volume::interpolationName(options.interpolation);
  m["unfurl:scale"] = std::to_string(options.scale);
  m["unfurl:voxel_size_um"] = std::to_string(volume.info().voxelSizeUm);
  m["unfurl:volume"] = volume.info().path.string();
  if (!options.neighbours.empty()) m["unfurl:neighbours"] = std::to_string(options.neighbours.size());
  return metadata;
}

// One output plane written tile by tile (clipped tiles, rows contiguous): a tiled TIFF (the floats
// encoded to its sample type) or a tiled EXR (the raw floats).
class PlaneWriter {
public:
  virtual ~PlaneWriter() = default;
  virtual void writeTile(int tx, int ty, const float* values, int width, int height) = 0;
  virtual void commit() = 0;
};

class TiffPlane final : public PlaneWriter {
public:
  TiffPlane(const fs::path& path, const RasterGrid& grid, const TiledTiffOptions& tiff, SampleEncoding encoding)
      : m_encoding(std::move(encoding)), m_writer(path, grid.width, grid.height, tiff) {}
  void writeTile(int tx, int ty, const float* values, int width, int height) override {
    const std::size_t n = std::size_t(width) * std::size_t(height);
    m_writer.writeTile(tx, ty, m_encoding.encode(values, n), std::size_t(width) * m_encoding.sampleSize());
  }
  void commit() override { m_writer.commit(); }

private:
  SampleEncoding m_encoding;
  TiledTiffWriter m_writer;
};

class ExrPlane final : public PlaneWriter {
public:
  ExrPlane(const fs::path& path, const RasterGrid& grid, const TiledExrOptions& exr)
      : m_writer(path, grid.width, grid.height, exr) {}
  void writeTile(int tx, int ty, const float* values, int width, int) override {
    m_writer.writeTile(tx, ty, values, std::size_t(width) * sizeof(float));
  }
  void commit() override { m_writer.commit(); }

private:
  TiledExrWriter m_writer;
};

// A plane of `type` in the format of `path`. TIFF integer types carry the encoding's value range.
std::unique_ptr<PlaneWriter> openPlane(const fs::path& path, const RasterGrid& grid, int tileSize, TileSampleType type,
                                       const SampleEncoding& encoding, const RenderOutput& output,
                                       ImageMetadata metadata) {
  if (imageFormatOf(path) == ImageFormat::Exr) {
    TiledExrOptions exr;
    exr.tileSize = tileSize;
    exr.sampleType = type;
    exr.compression = output.exrCompression;
    exr.metadata = std::move(metadata);
    return std::make_unique<ExrPlane>(path, grid, exr);
  }
  TiledTiffOptions tiff;
  tiff.tileSize = tileSize;
  tiff.sampleType = type;
  tiff.compression = output.compression;
  tiff.metadata = std::move(metadata);
  if (type != TileSampleType::Float32) {
    tiff.metadata.values["unfurl:value_range"] = std::to_string(encoding.lo) + " " + std::to_string(encoding.hi);
  }
  return std::make_unique<TiffPlane>(path, grid, tiff, encoding);
}

// Two outputs naming the same file would overwrite each other: an error before anything is written.
void checkDistinct(const std::vector<std::pair<const char*, fs::path>>& outputs) {
  std::vector<std::pair<const char*, fs::path>> seen;
  for (const auto& [what, path] : outputs) {
    if (path.empty()) continue;
    std::error_code ec;
    fs::path key = fs::weakly_canonical(fs::absolute(path, ec), ec);
    if (ec) key = path.lexically_normal();
    for (const auto& [otherWhat, otherKey] : seen) {
      if (otherKey == key) {
        throw InvalidInputError(
            fileMessage(path, std::string("render: the ") + what + " and the " + otherWhat + " name the same file"));
      }
    }
    seen.emplace_back(what, key);
  }
}

// The outputs beside the rendered values: the validity mask and the spacing maps.
class ExtraOutputs {
public:
  ExtraOutputs(const RasterGrid& grid, const RenderOptions& options, const RenderOutput& output,
               const ImageMetadata& metadata) {
    if (!output.maskPath.empty()) {
      if (imageFormatOf(output.maskPath) != ImageFormat::Tiff) {
        throw InvalidInputError(fileMessage(output.maskPath, "render: the mask is an 8-bit TIFF (.tif or .tiff)"));
      }
      TiledTiffOptions mask;
      mask.tileSize = options.tileSize;
      mask.sampleType = TileSampleType::UInt8;
      mask.compression = TiffCompression::Deflate;
      mask.metadata = metadata;
      mask.metadata.values["unfurl:quantity"] = "validity mask: 255 = covered";
      m_mask.emplace(output.maskPath, grid.width, grid.height, mask);
    }
    SampleEncoding raw;
    raw.type = TileSampleType::Float32;
    const auto spacing = [&](const fs::path& path, const char* direction) -> std::unique_ptr<PlaneWriter> {
      if (path.empty()) return nullptr;
      ImageMetadata m = metadata;
      m.values["unfurl:quantity"] = std::string("sheet spacing along ") + direction +
                                    " (voxels): the distance to the next surface; NaN where the ray "
                                    "meets none within unfurl:spacing_max_distance or the pixel is not covered";
      m.values["unfurl:spacing_max_distance"] = std::to_string(options.spacingMaxDistance);
      return openPlane(path, grid, options.tileSize, TileSampleType::Float32, raw, output, std::move(m));
    };
    m_spacing = spacing(output.spacingPath, "+normal");
    m_spacingBack = spacing(output.spacingBackPath, "-normal");
  }

  void add(const RenderedTile& t) {
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    if (m_mask) {
      m_maskBytes.resize(n);
      for (std::size_t i = 0; i < n; ++i) m_maskBytes[i] = t.mask[i] ? 255 : 0;
      m_mask->writeTile(t.tileX, t.tileY, m_maskBytes.data(), std::size_t(t.rect.width));
    }
    if (m_spacing) m_spacing->writeTile(t.tileX, t.tileY, t.spacing, t.rect.width, t.rect.height);
    if (m_spacingBack) m_spacingBack->writeTile(t.tileX, t.tileY, t.spacingBack, t.rect.width, t.rect.height);
  }

  void commit() {
    if (m_mask) m_mask->commit();
    if (m_spacing) m_spacing->commit();
    if (m_spacingBack) m_spacingBack->commit();
  }

private:
  std::optional<TiledTiffWriter> m_mask;
  std::vector<std::uint8_t> m_maskBytes;
  std::unique_ptr<PlaneWriter> m_spacing, m_spacingBack;
};

// The PNG preview: block means at an integer reduction factor, stretched to their 0.5–99.5 % range.
class PreviewBuilder {
public:
  PreviewBuilder(const RasterGrid& grid, const RenderOutput& output) : m_path(output.previewPath) {
    if (m_path.empty()) return;
    const int maxSide = std::max(1, output.previewMaxSide);
    m_factor = std::max(1, (std::max(grid.width, grid.height) + maxSide - 1) / maxSide);
    m_width = (grid.width + m_factor - 1) / m_factor;
    m_height = (grid.height + m_factor - 1) / m_factor;
    m_sum.assign(std::size_t(m_width) * std::size_t(m_height), 0.0);
    m_count.assign(m_sum.size(), 0);
  }

  // Adds a tile's plane `values` (rect.width × rect.height).
  void add(const RenderedTile& t, const float* values) {
    if (m_sum.empty()) return;
    for (int y = 0; y < t.rect.height; ++y) {
      for (int x = 0; x < t.rect.width; ++x) {
        const std::size_t i = std::size_t(y) * std::size_t(t.rect.width) + std::size_t(x);
        if (!t.mask[i]) continue;
        const std::size_t j =
            std::size_t((t.rect.y0 + y) / m_factor) * std::size_t(m_width) + std::size_t((t.rect.x0 + x) / m_factor);
        m_sum[j] += values[i];
        ++m_count[j];
      }
    }
  }

  void write() const {
    if (m_sum.empty()) return;
    std::vector<float> covered;
    for (std::size_t j = 0; j < m_sum.size(); ++j) {
      if (m_count[j] > 0) covered.push_back(float(m_sum[j] / m_count[j]));
    }
    float plo = 0.0f, phi = 1.0f;
    if (!covered.empty()) {
      std::sort(covered.begin(), covered.end());
      plo = covered[std::size_t(0.005 * double(covered.size() - 1))];
      phi = covered[std::size_t(0.995 * double(covered.size() - 1))];
    }
    Image8 preview(m_width, m_height, 1, 0);
    for (std::size_t j = 0; j < m_sum.size(); ++j) {
      if (m_count[j] == 0) continue;
      const double v = (m_sum[j] / m_count[j] - plo) / std::max(1e-30, double(phi - plo));
      preview.data()[j] = std::uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
    }
    writePng(m_path, preview, {{"unfurl:preview_factor", std::to_string(m_factor)}});
  }

private:
  fs::path m_path;
  int m_factor = 1, m_width = 0, m_height = 0;
  std::vector<double> m_sum;
  std::vector<std::uint32_t> m_count;
};

// The options with the spacing rays on when an output asks for a spacing map.
RenderOptions withSpacing(const RenderOptions& options, const RenderOutput& output) {
  RenderOptions traced = options;
  traced.traceSpacing = options.traceSpacing || !output.spacingPath.empty() || !output.spacingBackPath.empty();
  return traced;
}

}  // namespace

namespace detail {

void validateRenderOptions(const RenderOptions& options) { validate(options); }

RenderResult renderGridToImage(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                               const fs::path& path, const RenderOutput& output, const TileRenderer& render) {
  validate(options);
  const TileSampleType type = valueSampleType(imageFormatOf(path), output, path);
  checkDistinct({{"output", path},
                 {"mask", output.maskPath},
                 {"spacing map", output.spacingPath},
                 {"back spacing map", output.spacingBackPath},
                 {"preview", output.previewPath}});
  const SampleEncoding encoding = encodingFor(volume, type, output);
  const ImageMetadata metadata = renderMetadata(volume, options, output);
  const std::unique_ptr<PlaneWriter> writer = openPlane(path, grid, options.tileSize, type, encoding, output, metadata);
  ExtraOutputs extras(grid, options, output, metadata);
  PreviewBuilder preview(grid, output);
  const RenderResult result = render([&](const RenderedTile& t) {
    preview.add(t, t.values);
    if (output.observer) output.observer(t);
    extras.add(t);
    writer->writeTile(t.tileX, t.tileY, t.values, t.rect.width, t.rect.height);
  });
  writer->commit();
  extras.commit();
  preview.write();
  return result;
}

}  // namespace detail

namespace {

using detail::renderGridToImage;
using detail::TileRenderer;
using detail::TileSink;

// renderLayers over the tiles of `grid` that `render` produces (options: Layers, spacing rays set).
RenderResult renderGridLayers(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                              const fs::path& target, const RenderOutput& output, const TileRenderer& render) {
  validate(options);
  const std::string ext = lowerExtension(target);
  if (ext == ".tif" || ext == ".tiff") {
    throw InvalidInputError(
        fileMessage(target, "render: a layer stack goes into a folder (00.tif ...) or one multi-part .exr file"));
  }
  const bool exr = ext == ".exr";
  const TileSampleType type = valueSampleType(exr ? ImageFormat::Exr : ImageFormat::Tiff, output, target);
  const std::vector<double> offsets = sampleOffsets(options);
  const int digits = options.layers > 100 ? 3 : 2;
  const auto layerName = [&](const char* prefix, std::size_t k, const char* suffix) {
    char name[48];
    std::snprintf(name, sizeof name, "%s%0*zu%s", prefix, digits, k, suffix);
    return std::string(name);
  };
  std::vector<std::pair<const char*, fs::path>> outputs{{"layer stack", target}};
  if (!exr) {
    outputs.clear();
    for (std::size_t k = 0; k < offsets.size(); ++k) outputs.emplace_back("layer", target / layerName("", k, ".tif"));
  }
  outputs.insert(outputs.end(), {{"mask", output.maskPath},
                                 {"spacing map", output.spacingPath},
                                 {"back spacing map", output.spacingBackPath},
                                 {"preview", output.previewPath}});
  checkDistinct(outputs);

  const SampleEncoding encoding = encodingFor(volume, type, output);
  const ImageMetadata metadata = renderMetadata(volume, options, output);
  std::optional<MultiPartExrWriter> stack;
  std::vector<std::unique_ptr<PlaneWriter>> files;
  if (exr) {
    std::vector<ExrPartOptions> parts(offsets.size());
    for (std::size_t k = 0; k < offsets.size(); ++k) {
      parts[k].name = layerName("layer_", k, "");
      parts[k].sampleType = type;
      parts[k].compression = output.exrCompression;
      parts[k].metadata = metadata;
      parts[k].metadata.values["unfurl:layer_offset"] = std::to_string(offsets[k]);
    }
    stack.emplace(target, grid.width, grid.height, options.tileSize, std::move(parts));
  } else {
    std::error_code ec;
    fs::create_directories(target, ec);
    if (ec) throw IoError(fileMessage(target, "cannot create the layer folder: " + ec.message()));
    for (std::size_t k = 0; k < offsets.size(); ++k) {
      ImageMetadata m = metadata;
      m.values["unfurl:layer_offset"] = std::to_string(offsets[k]);
      files.push_back(openPlane(outputs[k].second, grid, options.tileSize, type, encoding, output, std::move(m)));
    }
  }
  ExtraOutputs extras(grid, options, output, metadata);
  // The preview shows the centre layer (the surface when the offset is 0).
  PreviewBuilder preview(grid, output);
  const std::size_t centre = (offsets.size() - 1) / 2;
  const RenderResult result = render([&](const RenderedTile& t) {
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    preview.add(t, t.values + centre * n);
    if (output.observer) output.observer(t);
    extras.add(t);
    for (std::size_t k = 0; k < offsets.size(); ++k) {
      if (stack) {
        stack->writeTile(int(k), t.tileX, t.tileY, t.values + k * n, std::size_t(t.rect.width) * sizeof(float));
      } else {
        files[k]->writeTile(t.tileX, t.tileY, t.values + k * n, t.rect.width, t.rect.height);
      }
    }
  });
  if (stack) stack->commit();
  for (auto& f : files) f->commit();
  extras.commit();
  preview.write();
  return result;
}

// A source's grid is cut into the output's tiles: the two tile sizes must agree.
void checkSourceTiles(const TileGeometrySource& source, const RenderOptions& options) {
  if (source.grid().tileSize != options.tileSize) {
    throw InvalidInputError("render: the geometry source's tiles are " + std::to_string(source.grid().tileSize) +
                            " px, the options' " + std::to_string(options.tileSize) + " px");
  }
}

RenderOptions layersWithSpacing(const RenderOptions& layerOptions, const RenderOutput& output) {
  RenderOptions options = withSpacing(layerOptions, output);
  options.method = RenderMethod::Layers;
  return options;
}

}  // namespace

ImageFormat imageFormatOf(const std::filesystem::path& path) {
  const std::string ext = lowerExtension(path);
  if (ext == ".tif" || ext == ".tiff") return ImageFormat::Tiff;
  if (ext == ".exr") return ImageFormat::Exr;
  throw InvalidInputError(
      fileMessage(path, "unknown image extension '" + path.extension().string() + "' (use .tif, .tiff or .exr)"));
}

RenderResult renderToImage(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                           const RenderOptions& renderOptions, const std::filesystem::path& path,
                           const RenderOutput& output) {
  const RenderOptions options = withSpacing(renderOptions, output);
  validate(options);
  return renderGridToImage(volume, makeRasterGrid(map, options.scale, options.tileSize), options, path, output,
                           [&](const TileSink& sink) { return renderTiles(volume, mesh, map, options, sink); });
}

RenderResult renderToImage(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& renderOptions,
                           const std::filesystem::path& path, const RenderOutput& output) {
  const RenderOptions options = withSpacing(renderOptions, output);
  checkSourceTiles(source, options);
  return renderGridToImage(volume, source.grid(), options, path, output,
                           [&](const TileSink& sink) { return renderTiles(volume, source, options, sink); });
}

RenderResult renderLayers(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                          const RenderOptions& layerOptions, const std::filesystem::path& target,
                          const RenderOutput& output) {
  const RenderOptions options = layersWithSpacing(layerOptions, output);
  validate(options);
  return renderGridLayers(volume, makeRasterGrid(map, options.scale, options.tileSize), options, target, output,
                          [&](const TileSink& sink) { return renderTiles(volume, mesh, map, options, sink); });
}

RenderResult renderLayers(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& layerOptions,
                          const std::filesystem::path& target, const RenderOutput& output) {
  const RenderOptions options = layersWithSpacing(layerOptions, output);
  checkSourceTiles(source, options);
  return renderGridLayers(volume, source.grid(), options, target, output,
                          [&](const TileSink& sink) { return renderTiles(volume, source, options, sink); });
}

}  // namespace unfurl::texture
