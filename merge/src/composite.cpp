// The merge's composite: several segments rendered into one canvas, tile by tile (see composite.hpp).

#include "unfurl/merge/composite.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "unfurl/core/error.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/segment/topology.hpp"
#include "unfurl/texture/render_output.hpp"

namespace unfurl::merge {

using texture::checkMeshInVolume;
using texture::makeRasterGrid;
using texture::PixelRect;
using texture::PointRenderer;
using texture::RasterGrid;
using texture::RasterOptions;
using texture::RenderedTile;
using texture::renderGridToImage;
using texture::RenderMethod;
using texture::RenderOptions;
using texture::RenderOutput;
using texture::RenderResult;
using texture::TileGeometry;
using texture::TileSink;
using texture::UvRasterizer;
using texture::validateRenderOptions;

const char* compositeModeName(CompositeMode mode) noexcept {
  return mode == CompositeMode::Feather ? "feather" : "stretch";
}

CompositeMode parseCompositeMode(const std::string& name) {
  if (name == "feather") return CompositeMode::Feather;
  if (name == "stretch") return CompositeMode::LowerStretch;
  throw InvalidInputError("unknown composite mode '" + name + "' (use feather or stretch)");
}

namespace {

// What a tile needs of one source: its rasterizer, its pixel box and its per-vertex or per-face score.
struct Source {
  flatten::UvMap map;  // the rasterizer keeps a pointer to its uv
  std::unique_ptr<UvRasterizer> raster;
  PixelRect box;              // pixels its canvas uv may cover
  std::vector<double> score;  // Feather: per-vertex boundary distance; LowerStretch: per-face L2
};

struct Work {
  int tx = 0, ty = 0;
  PixelRect rect;
  TileGeometry geometry;
  std::vector<float> values;
  std::vector<std::uint8_t> mask, from;                            // from: 1 + source index, 0 none
  std::vector<std::vector<float>> candidateValue, candidateScore;  // per meeting source, per pixel
  std::vector<std::size_t> meeting;
  std::uint64_t samples = 0;
  float minValue = 0.0f, maxValue = 0.0f;
};

constexpr const char* kPerSegment =
    "composite: layers, neighbour clamping and spacing maps are per segment (render them)";

bool meets(const PixelRect& a, const PixelRect& b) {
  return a.x0 < b.x0 + b.width && b.x0 < a.x0 + a.width && a.y0 < b.y0 + b.height && b.y0 < a.y0 + a.height;
}

}  // namespace

struct CompositeCanvas::Impl {
  const volume::Volume& volume;
  const std::vector<CompositeSource>& sources;
  CompositeOptions composite;
  RasterGrid grid;
  std::vector<Source> prepared;

  Impl(const volume::Volume& v, const std::vector<CompositeSource>& s, const CompositeOptions& c)
      : volume(v), sources(s), composite(c) {}
};

CompositeCanvas::CompositeCanvas(const volume::Volume& volume, const std::vector<CompositeSource>& sources,
                                 Vec2d canvasMin, Vec2d canvasMax, const RenderOptions& options,
                                 const CompositeOptions& composite)
    : m_impl(std::make_unique<Impl>(volume, sources, composite)) {
  RasterGrid& grid = m_impl->grid;
  std::vector<Source>& prepared = m_impl->prepared;
  validateRenderOptions(options);
  if (options.method == RenderMethod::Layers || options.clampToNeighbours || options.traceSpacing) {
    throw InvalidInputError(kPerSegment);
  }
  if (sources.empty() || sources.size() > 254) {
    throw InvalidInputError("composite: needs 1 to 254 sources, got " + std::to_string(sources.size()));
  }
  if (!(composite.featherWidth >= 0.0) || !std::isfinite(composite.featherWidth)) {
    throw InvalidInputError("composite: featherWidth must be >= 0");
  }
  flatten::UvMap canvas;
  canvas.uv = {canvasMin, canvasMax};
  canvas.min = canvasMin;
  canvas.max = canvasMax;
  grid = makeRasterGrid(canvas, options.scale, options.tileSize);
  RasterOptions rasterOptions;
  rasterOptions.flatNormals = options.flatNormals;
  prepared.resize(sources.size());
  for (std::size_t s = 0; s < sources.size(); ++s) {
    const CompositeSource& src = sources[s];
    if (src.mesh == nullptr) throw InvalidInputError("composite: source " + std::to_string(s) + " has no mesh");
    if (src.canvasUv.size() != src.mesh->vertexCount()) {
      throw InvalidInputError("composite: source " + std::to_string(s) + " has " + std::to_string(src.canvasUv.size()) +
                              " uv for " + std::to_string(src.mesh->vertexCount()) + " vertices");
    }
    checkMeshInVolume(volume, *src.mesh);
    Source& p = prepared[s];
    p.map.uv = src.canvasUv;
    p.map.min = canvasMin;
    p.map.max = canvasMax;
    p.raster = std::make_unique<UvRasterizer>(*src.mesh, p.map, grid, rasterOptions);
    // The pixel box of the source's uv (one pixel of slack on each side).
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const segment::Face& f : src.mesh->faces) {
      for (const std::uint32_t v : f) {
        const Vec2d q = src.canvasUv[v];
        const double px = (q.x - grid.uvMin.x) * grid.scale, py = (grid.uvMax.y - q.y) * grid.scale;
        x0 = std::min(x0, px), x1 = std::max(x1, px), y0 = std::min(y0, py), y1 = std::max(y1, py);
      }
    }
    const int bx0 = std::max(0, int(std::floor(x0)) - 1), by0 = std::max(0, int(std::floor(y0)) - 1);
    const int bx1 = std::min(grid.width, int(std::ceil(x1)) + 1), by1 = std::min(grid.height, int(std::ceil(y1)) + 1);
    p.box = {bx0, by0, std::max(0, bx1 - bx0), std::max(0, by1 - by0)};
    p.score = composite.mode == CompositeMode::Feather
                  ? segment::boundaryDistances(*src.mesh)
                  : flatten::computeMetrics(*src.mesh, src.canvasUv, {true}).faceL2;
  }
}

CompositeCanvas::~CompositeCanvas() = default;

const RasterGrid& CompositeCanvas::grid() const noexcept { return m_impl->grid; }

RenderResult CompositeCanvas::renderTiles(const RenderOptions& options, const TileSink& sink,
                                          std::vector<std::uint64_t>* pixelsFrom) const {
  const volume::Volume& volume = m_impl->volume;
  const std::vector<CompositeSource>& sources = m_impl->sources;
  const CompositeOptions& composite = m_impl->composite;
  const RasterGrid& grid = m_impl->grid;
  const std::vector<Source>& prepared = m_impl->prepared;
  RenderResult r;
  r.grid = grid;
  const int tilesX = grid.tilesX();
  const int row1 = options.tileRow1 < 0 ? grid.tilesY() : options.tileRow1;
  if (options.tileRow0 < 0 || row1 > grid.tilesY() || options.tileRow0 > row1) {
    throw InvalidInputError("composite: the tile rows [" + std::to_string(options.tileRow0) + ", " +
                            std::to_string(row1) + ") are not a band of the canvas's " + std::to_string(grid.tilesY()) +
                            " rows");
  }
  const long long firstTile = (long long)options.tileRow0 * tilesX;
  const long long tileCount = (long long)(row1 - options.tileRow0) * tilesX;
  const int inFlight =
      options.tilesInFlight > 0 ? options.tilesInFlight : std::max(2, 2 * tbb::this_task_arena::max_concurrency());
  std::vector<std::unique_ptr<Work>> pool(std::size_t(inFlight) + 1);
  for (auto& w : pool) w = std::make_unique<Work>();
  tbb::enumerable_thread_specific<std::unique_ptr<PointRenderer>> renderers;
  long long next = 0, done = 0;
  float minValue = std::numeric_limits<float>::infinity(), maxValue = -minValue;
  tbb::parallel_pipeline(
      std::size_t(inFlight),
      tbb::make_filter<void, Work*>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) -> Work* {
        if (next >= tileCount || options.progress.cancelled()) {
          fc.stop();
          return nullptr;
        }
        Work* w = pool[std::size_t(next % (long long)pool.size())].get();
        w->tx = int((firstTile + next) % tilesX);
        w->ty = int((firstTile + next) / tilesX);
        ++next;
        return w;
      }) & tbb::make_filter<Work*, Work*>(tbb::filter_mode::parallel, [&](Work* w) {
        auto& point = renderers.local();
        if (!point) point = std::make_unique<PointRenderer>(volume, options);
        w->rect = grid.tile(w->tx, w->ty);
        const std::size_t n = std::size_t(w->rect.width) * std::size_t(w->rect.height);
        w->meeting.clear();
        w->samples = 0;
        for (std::size_t s = 0; s < prepared.size(); ++s) {
          if (!meets(prepared[s].box, w->rect)) continue;
          const std::size_t k = w->meeting.size();
          w->meeting.push_back(s);
          if (w->candidateValue.size() <= k) {
            w->candidateValue.resize(k + 1);
            w->candidateScore.resize(k + 1);
          }
          auto& values = w->candidateValue[k];
          auto& scores = w->candidateScore[k];
          values.assign(n, 0.0f);
          scores.assign(n, -std::numeric_limits<float>::infinity());  // -inf: not covered
          prepared[s].raster->rasterizeTile(w->tx, w->ty, w->geometry);
          const TileGeometry& g = w->geometry;
          const segment::Mesh& mesh = *sources[s].mesh;
          for (std::size_t i = 0; i < n; ++i) {
            if (!g.covered[i]) continue;
            values[i] = (*point)(g.point[i], g.normal[i]);
            const auto f = std::size_t(g.face[i]);
            if (composite.mode == CompositeMode::Feather) {
              const segment::Face& face = mesh.faces[f];
              double d = 0.0;
              for (int c = 0; c < 3; ++c) {
                d += g.barycentric[i][std::size_t(c)] * prepared[s].score[face[std::size_t(c)]];
              }
              scores[i] = float(d);
            } else {
              const double l2 = prepared[s].score[f];
              scores[i] = std::isfinite(l2) ? float(-l2) : -std::numeric_limits<float>::max();
            }
          }
          w->samples += g.coveredCount * point->samplesPerPoint();
        }
        // Combine per pixel, sources in index order.
        w->values.assign(n, 0.0f);
        w->mask.assign(n, 0);
        w->from.assign(n, 0);
        w->minValue = std::numeric_limits<float>::infinity();
        w->maxValue = -w->minValue;
        const float width = float(composite.featherWidth);
        for (std::size_t i = 0; i < n; ++i) {
          int best = -1;
          for (std::size_t k = 0; k < w->meeting.size(); ++k) {
            const float sc = w->candidateScore[k][i];
            if (sc == -std::numeric_limits<float>::infinity()) continue;
            if (best < 0 || sc > w->candidateScore[std::size_t(best)][i]) best = int(k);
          }
          if (best < 0) continue;
          float v = w->candidateValue[std::size_t(best)][i];
          if (composite.mode == CompositeMode::Feather && width > 0.0f) {
            const float top = w->candidateScore[std::size_t(best)][i];
            double sum = 0.0, weights = 0.0;
            for (std::size_t k = 0; k < w->meeting.size(); ++k) {
              const float weight = w->candidateScore[k][i] - (top - width);
              if (!(weight > 0.0f)) continue;
              sum += double(weight) * w->candidateValue[k][i];
              weights += weight;
            }
            v = float(sum / weights);
          }
          w->values[i] = v;
          w->mask[i] = 1;
          w->from[i] = std::uint8_t(1 + w->meeting[std::size_t(best)]);
          w->minValue = std::min(w->minValue, v);
          w->maxValue = std::max(w->maxValue, v);
        }
        return w;
      }) & tbb::make_filter<Work*, void>(tbb::filter_mode::serial_in_order, [&](Work* w) {
        const std::size_t n = w->values.size();
        std::uint64_t covered = 0;
        for (std::size_t i = 0; i < n; ++i) {
          if (w->from[i] == 0) continue;
          ++covered;
          if (pixelsFrom != nullptr) ++(*pixelsFrom)[w->from[i] - 1u];
        }
        sink({w->tx, w->ty, w->rect, w->values.data(), w->mask.data(), nullptr, 1, nullptr, nullptr, w->from.data()});
        r.coveredPixels += covered;
        r.samples += w->samples;
        if (covered > 0) {
          minValue = std::min(minValue, w->minValue);
          maxValue = std::max(maxValue, w->maxValue);
        }
        ++done;
        options.progress.report(double(done) / double(tileCount),
                                "composite " + std::to_string(done) + "/" + std::to_string(tileCount) + " tiles");
      }));
  options.progress.check();
  if (r.coveredPixels > 0) {
    r.minValue = minValue;
    r.maxValue = maxValue;
  }
  return r;
}

TiledTiffOptions sourceImageOptions(int tileSize) {
  TiledTiffOptions o;
  o.tileSize = tileSize;
  o.sampleType = TileSampleType::UInt8;
  o.metadata.values["unfurl:quantity"] = "source segment: 0 none, k = source k - 1";
  return o;
}

CompositeResult renderComposite(const volume::Volume& volume, const std::vector<CompositeSource>& sources,
                                Vec2d canvasMin, Vec2d canvasMax, const RenderOptions& options,
                                const CompositeOptions& composite, const std::filesystem::path& path,
                                const RenderOutput& output) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!output.spacingPath.empty() || !output.spacingBackPath.empty()) throw InvalidInputError(kPerSegment);
  const CompositeCanvas canvas(volume, sources, canvasMin, canvasMax, options, composite);
  const RasterGrid& grid = canvas.grid();
  std::optional<TiledTiffWriter> sourceImage;
  if (!composite.sourceImagePath.empty()) {
    sourceImage.emplace(composite.sourceImagePath, grid.width, grid.height, sourceImageOptions(options.tileSize));
  }
  CompositeResult result;
  result.pixelsFrom.assign(sources.size(), 0);
  const auto render = [&](const TileSink& sink) {
    return canvas.renderTiles(
        options,
        [&](const RenderedTile& t) {
          sink(t);
          if (sourceImage) sourceImage->writeTile(t.tileX, t.tileY, t.label, std::size_t(t.rect.width));
        },
        &result.pixelsFrom);
  };
  result.render = renderGridToImage(volume, grid, options, path, output, render);
  if (sourceImage) sourceImage->commit();
  result.render.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace unfurl::merge
