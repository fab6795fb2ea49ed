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

#include "unfurl/core/error.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/texture/render_output.hpp"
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

void validateRenderOptions(const RenderOptions& o) {
  auto bad = [](const std::string& what) { throw InvalidInputError("render: " + what); };
  if (!(o.radius >= 0.0) || !std::isfinite(o.radius)) bad("radius must be finite and >= 0");
  if (!(o.interval > 0.0) || !std::isfinite(o.interval)) bad("interval must be positive");
  if (o.direction < -1 || o.direction > 1) bad("direction must be -1, 0 or 1");
  if (!std::isfinite(o.offset) || std::abs(o.offset) > 4096.0) bad("offset must be finite, within ±4096 voxels");
  if (o.radius / o.interval > 4096.0) bad("radius / interval exceeds 4096 samples per side");
  if (!(o.neighbourMargin >= 0.0)) bad("neighbour margin must be >= 0");
  if (o.tilesInFlight < 0) bad("tilesInFlight must be >= 0");
  if (o.tileRow0 < 0) bad("tileRow0 must be >= 0");
  if (o.tileRow1 >= 0 && o.tileRow1 < o.tileRow0) {
    bad("the tile rows [" + std::to_string(o.tileRow0) + ", " + std::to_string(o.tileRow1) + ") are not a band");
  }
  if (o.method == RenderMethod::Layers && (o.layers < 1 || o.layers > 1000)) bad("layers must be in [1, 1000]");
  if (!(o.spacingMaxDistance > 0.0) || o.spacingMaxDistance > 1e6) bad("spacingMaxDistance must be in (0, 1e6] voxels");
  for (const segment::Mesh* m : o.neighbours) {
    if (m == nullptr) bad("a neighbour surface is null");
  }
}

namespace {

// The surfaces the normal rays see: the segment (surface 0), then the neighbours.
std::vector<const segment::Mesh*> rayScene(const segment::Mesh& mesh, const RenderOptions& o) {
  std::vector<const segment::Mesh*> scene{&mesh};
  scene.insert(scene.end(), o.neighbours.begin(), o.neighbours.end());
  return scene;
}

}  // namespace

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

namespace {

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
  // The band of tile rows (the whole grid by default).
  const int row1 = options.tileRow1 < 0 ? tilesY : options.tileRow1;
  if (row1 > tilesY || options.tileRow0 > row1) {
    throw InvalidInputError("render: the tile rows [" + std::to_string(options.tileRow0) + ", " + std::to_string(row1) +
                            ") are outside the grid's " + std::to_string(tilesY) + " rows");
  }
  const long long firstTile = (long long)options.tileRow0 * tilesX;
  const long long tileCount = (long long)(row1 - options.tileRow0) * tilesX;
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

  long long next = 0, done = 0;  // counted from firstTile
  float minValue = std::numeric_limits<float>::infinity(), maxValue = -minValue;
  tbb::parallel_pipeline(
      std::size_t(inFlight),
      tbb::make_filter<void, TileWork*>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) -> TileWork* {
        if (next >= tileCount || options.progress.cancelled()) {
          fc.stop();
          return nullptr;
        }
        TileWork* w = pool[std::size_t(next % (long long)pool.size())].get();
        w->tx = int((firstTile + next) % tilesX);
        w->ty = int((firstTile + next) / tilesX);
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
  validateRenderOptions(options);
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
  validateRenderOptions(options);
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
  validateRenderOptions(options);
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

}  // namespace unfurl::texture
