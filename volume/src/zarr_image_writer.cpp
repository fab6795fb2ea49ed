// OME-Zarr image writer (render outputs): one 2-D image (y, x) or a layer stack (z, y, x), fed in
// blocks; a chunk is encoded and written as soon as every one of its pixels is in.

#include <algorithm>
#include <atomic>
#include <cstring>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "unfurl/core/error.hpp"
#include "unfurl/volume/zarr_write.hpp"
#include "zarr_write_support.hpp"

namespace unfurl::volume {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using namespace detail;

struct ZarrImageWriter::Impl {
  struct Pending {
    std::vector<std::uint8_t> data;  // the whole chunk, padded with 0
    std::vector<bool> written;       // per pixel of the chunk
    std::size_t count = 0;           // pixels written (inside the level)
  };
  // One pyramid level: its size, chunk grid, chunks in progress and chunks done.
  struct Level {
    int width = 0, height = 0;
    std::array<int, 3> grid{};  // chunks per axis: layers, y, x
    std::map<std::size_t, Pending> pending;
    std::vector<bool> done;
  };

  fs::path output, partial;
  ZarrImageOptions options;
  int layers = 0;              // 0: a 2-D image
  std::array<int, 3> chunk{};  // layers, y, x (layers 1 for an image)
  std::vector<Level> levels;   // levels[0]: the full resolution
  std::mutex mutex;
  std::atomic<std::uint64_t> bytes{0}, chunks{0};
  bool finished = false;

  int depth() const { return std::max(layers, 1); }
  std::size_t chunkPixels() const { return std::size_t(chunk[0]) * chunk[1] * chunk[2]; }
  // Pixels of chunk (c0, c1, c2) of level k inside the level.
  std::size_t validPixels(const Level& L, int c0, int c1, int c2) const {
    return std::size_t(std::min(chunk[0], depth() - c0 * chunk[0])) * std::min(chunk[1], L.height - c1 * chunk[1]) *
           std::min(chunk[2], L.width - c2 * chunk[2]);
  }
  fs::path chunkPath(std::size_t k, int c0, int c1, int c2) const {
    fs::path p = partial / std::to_string(k);
    if (layers > 0) p /= std::to_string(c0);
    return p / std::to_string(c1) / std::to_string(c2);
  }
  std::size_t allPending() const {
    std::size_t n = 0;
    for (const Level& L : levels) n += L.pending.size();
    return n;
  }

  // Stores pixels [x0, x0 + w) × [y0, y0 + h) of layers [layer0, layer0 + layerCount) of level k
  // (values already quantized, layerCount × h × w, x fastest); every chunk this completes is
  // written and its means passed on to level k + 1.
  void write(std::size_t k, int x0, int y0, int w, int h, int layer0, int layerCount, const float* data);
  // The 2 × 2 means of a complete level-k chunk, written into level k + 1.
  void passOn(std::size_t k, int c0, int c1, int c2, const std::vector<std::uint8_t>& chunkData);
};

namespace {

float loadValue(const std::uint8_t* in, ZarrDtype d) {
  if (d == ZarrDtype::UInt8) return float(*in);
  if (d == ZarrDtype::UInt16) return float(std::uint16_t(in[0] | (in[1] << 8)));
  float v;
  std::memcpy(&v, in, sizeof v);
  return v;
}

}  // namespace

int zarrImageLevels(int width, int height, int requested) {
  int levels = 1;
  while (levels < requested && (width > 1 || height > 1)) {
    width = (width + 1) / 2, height = (height + 1) / 2;
    ++levels;
  }
  return levels;
}

void ZarrImageWriter::Impl::write(std::size_t k, int x0, int y0, int w, int h, int layer0, int layerCount,
                                  const float* data) {
  Level& L = levels[k];
  const std::size_t es = std::size_t(elementSize(options.dtype));
  const auto& c = chunk;
  for (int c0 = layer0 / c[0]; c0 <= (layer0 + layerCount - 1) / c[0]; ++c0)
    for (int c1 = y0 / c[1]; c1 <= (y0 + h - 1) / c[1]; ++c1)
      for (int c2 = x0 / c[2]; c2 <= (x0 + w - 1) / c[2]; ++c2) {
        const std::size_t index = (std::size_t(c0) * L.grid[1] + c1) * L.grid[2] + c2;
        Pending complete;
        {
          std::lock_guard lock(mutex);
          if (L.done[index])
            throw InvalidInputError(fileMessage(output, "zarr image: a pixel of chunk " +
                                                            chunkPath(k, c0, c1, c2).filename().string() +
                                                            " of level " + std::to_string(k) + " was written twice"));
          Pending& p = L.pending[index];
          if (p.data.empty()) {
            p.data.assign(chunkPixels() * es, 0);
            p.written.assign(chunkPixels(), false);
          }
          const int l0 = std::max(layer0, c0 * c[0]), l1 = std::min(layer0 + layerCount, (c0 + 1) * c[0]);
          const int ya = std::max(y0, c1 * c[1]), yb = std::min(y0 + h, (c1 + 1) * c[1]);
          const int xa = std::max(x0, c2 * c[2]), xb = std::min(x0 + w, (c2 + 1) * c[2]);
          for (int l = l0; l < l1; ++l)
            for (int y = ya; y < yb; ++y)
              for (int x = xa; x < xb; ++x) {
                const std::size_t q = (std::size_t(l - c0 * c[0]) * c[1] + (y - c1 * c[1])) * c[2] + (x - c2 * c[2]);
                if (p.written[q])
                  throw InvalidInputError(fileMessage(output, "zarr image: pixel (" + std::to_string(x) + ", " +
                                                                  std::to_string(y) + ") of layer " +
                                                                  std::to_string(l) + " was written twice"));
                p.written[q] = true;
                ++p.count;
                const float v = data[(std::size_t(l - layer0) * h + (y - y0)) * w + (x - x0)];
                storeValue(&p.data[q * es], quantize(v, options.dtype), options.dtype);
              }
          if (p.count == validPixels(L, c0, c1, c2)) {
            complete = std::move(p);
            L.pending.erase(index);
            L.done[index] = true;
          }
        }
        if (!complete.data.empty()) {
          std::error_code ec;
          fs::create_directories(chunkPath(k, c0, c1, c2).parent_path(), ec);
          bytes += writeChunk(chunkPath(k, c0, c1, c2), options.compression, es, complete.data);
          ++chunks;
          if (k + 1 < levels.size()) passOn(k, c0, c1, c2, complete.data);
        }
      }
}

void ZarrImageWriter::Impl::passOn(std::size_t k, int c0, int c1, int c2, const std::vector<std::uint8_t>& chunkData) {
  const Level& L = levels[k];
  const std::size_t es = std::size_t(elementSize(options.dtype));
  const int l0 = c0 * chunk[0], nl = std::min(chunk[0], depth() - l0);
  const int y0 = c1 * chunk[1], ny = std::min(chunk[1], L.height - y0);
  const int x0 = c2 * chunk[2], nx = std::min(chunk[2], L.width - x0);
  // The chunk's sides are even, so its pixels' 2 × 2 blocks are its own.
  const int w = (nx + 1) / 2, h = (ny + 1) / 2;
  std::vector<float> down(std::size_t(nl) * h * w);
  for (int l = 0; l < nl; ++l)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double sum = 0.0;
        int n = 0;
        for (int dy = 0; dy < 2 && 2 * y + dy < ny; ++dy)
          for (int dx = 0; dx < 2 && 2 * x + dx < nx; ++dx) {
            const std::size_t q = (std::size_t(l) * chunk[1] + (2 * y + dy)) * chunk[2] + (2 * x + dx);
            sum += double(loadValue(&chunkData[q * es], options.dtype));
            ++n;
          }
        down[(std::size_t(l) * h + y) * w + x] = float(sum / double(n));
      }
  write(k + 1, x0 / 2, y0 / 2, w, h, l0, nl, down.data());
}

ZarrImageWriter::ZarrImageWriter(const fs::path& output, int width, int height, int layers,
                                 const ZarrImageOptions& options)
    : m_impl(std::make_unique<Impl>()) {
  Impl& m = *m_impl;
  m.output = output, m.options = options, m.layers = layers;
  if (width < 1 || height < 1 || layers < 0)
    throw InvalidInputError(fileMessage(output, "zarr image: the size must be at least 1 x 1 pixels"));
  if (options.levels < 1 || options.levels > 16)
    throw InvalidInputError(
        fileMessage(output, "zarr image: levels must be 1-16, got " + std::to_string(options.levels)));
  m.chunk = {layers > 0 ? std::clamp(options.chunks[0], 1, layers) : 1, options.chunks[1], options.chunks[2]};
  for (int a = 1; a < 3; ++a)
    if (m.chunk[a] < 1 || m.chunk[a] > 65536)
      throw InvalidInputError(
          fileMessage(output, "zarr image: chunk sizes must be 1-65536, got " + std::to_string(m.chunk[a])));
  if (options.levels > 1 && (m.chunk[1] % 2 != 0 || m.chunk[2] % 2 != 0))
    throw InvalidInputError(fileMessage(output, "zarr image: a pyramid needs even chunk sides"));
  const std::size_t es = std::size_t(elementSize(options.dtype));
  if (m.chunkPixels() * es > (std::size_t(1) << 30))
    throw InvalidInputError(fileMessage(output, "zarr image: a chunk is larger than the 1 GiB limit"));
  parseZarrCompression(options.compression.codec + ":" + std::to_string(options.compression.level) + ":" +
                       options.compression.shuffle);  // validates
  Json extra = Json::object();
  if (!options.attributesJson.empty()) {
    try {
      extra = Json::parse(options.attributesJson);
    } catch (const std::exception&) {
      throw InvalidInputError(fileMessage(output, "zarr image: attributesJson is not valid JSON"));
    }
    if (!extra.is_object())
      throw InvalidInputError(fileMessage(output, "zarr image: attributesJson is not a JSON object"));
  }
  std::error_code ec;
  const bool shared = !options.sharedPartial.empty();
  if (fs::exists(output, ec) && !options.overwrite && (!shared || options.sharedCreate))
    throw IoError(fileMessage(output, "already exists (remove it, or replace it with --overwrite)"));
  for (int k = 0; k < zarrImageLevels(width, height, options.levels); ++k) {
    Impl::Level L;
    L.width = std::max(1, (width + (1 << k) - 1) >> k);
    L.height = std::max(1, (height + (1 << k) - 1) >> k);
    L.grid = {(m.depth() + m.chunk[0] - 1) / m.chunk[0], (L.height + m.chunk[1] - 1) / m.chunk[1],
              (L.width + m.chunk[2] - 1) / m.chunk[2]};
    L.done.assign(std::size_t(L.grid[0]) * L.grid[1] * L.grid[2], false);
    m.levels.push_back(std::move(L));
  }
  fs::path partial = output;
  partial += ".partial-" + randomSuffix();
  m.partial = shared ? options.sharedPartial : partial;
  if (shared && !options.sharedCreate) {
    // Attach: the store and its metadata were made by the creating writer.
    if (!fs::exists(m.partial / "0" / ".zarray", ec))
      throw IoError(fileMessage(m.partial, "zarr image: the shared partial store has no 0/.zarray"));
    m.finished = true;  // nothing of this writer's to remove
    return;
  }
  for (std::size_t k = 0; k < m.levels.size(); ++k) fs::create_directories(m.partial / std::to_string(k), ec);
  if (ec) throw IoError(fileMessage(m.partial, "cannot create the folder: " + ec.message()));
  if (shared) m.finished = true;  // the folder outlives this writer
  try {
    writeJson(m.partial / ".zgroup", {{"zarr_format", 2}});
    Json chunks = layers > 0 ? Json{m.chunk[0], m.chunk[1], m.chunk[2]} : Json{m.chunk[1], m.chunk[2]};
    Json axes = Json::array();
    if (layers > 0) axes.push_back({{"name", "z"}, {"type", "space"}, {"unit", "micrometer"}});
    for (const char* a : {"y", "x"}) axes.push_back({{"name", a}, {"type", "space"}, {"unit", "micrometer"}});
    Json datasets = Json::array();
    for (std::size_t k = 0; k < m.levels.size(); ++k) {
      const Impl::Level& L = m.levels[k];
      Json shape = layers > 0 ? Json{layers, L.height, L.width} : Json{L.height, L.width};
      writeJson(m.partial / std::to_string(k) / ".zarray",
                zarrayJson(shape, chunks, options.dtype, options.compression));
      // A level-k pixel is the mean of 2^k × 2^k level-0 pixels: its centre sits (2^k − 1) / 2
      // level-0 pixels from theirs. Layers are not halved.
      const double f = double(1u << k), s = options.pixelSizeUm * f, t = options.pixelSizeUm * (f - 1.0) / 2.0;
      Json scale = layers > 0 ? Json{options.layerSpacingUm, s, s} : Json{s, s};
      Json transforms = Json::array({{{"type", "scale"}, {"scale", scale}}});
      if (k > 0)
        transforms.push_back({{"type", "translation"}, {"translation", layers > 0 ? Json{0.0, t, t} : Json{t, t}}});
      datasets.push_back({{"path", std::to_string(k)}, {"coordinateTransformations", transforms}});
    }
    Json multiscale = {{"version", "0.4"},
                       {"name", options.name.empty() ? output.stem().string() : options.name},
                       {"axes", axes},
                       {"datasets", datasets}};
    if (m.levels.size() > 1) {
      multiscale["type"] = "mean";
      multiscale["metadata"] = {{"method", "unfurl 2x2 mean of the stored values (integers rounded to nearest)"}};
    }
    Json attrs = {{"multiscales", Json::array({multiscale})}};
    if (!extra.empty()) attrs["unfurl"] = extra;
    writeJson(m.partial / ".zattrs", attrs);
  } catch (...) {
    if (!shared) fs::remove_all(m.partial, ec);
    throw;
  }
}

void publishZarrStore(const fs::path& partial, const fs::path& output, bool overwrite) {
  publishFolder(partial, output, overwrite);
}

ZarrImageWriter::~ZarrImageWriter() {
  if (m_impl && !m_impl->finished) {
    std::error_code ec;
    fs::remove_all(m_impl->partial, ec);
  }
}

void ZarrImageWriter::writeBlock(int x0, int y0, int w, int h, int layer0, int layerCount, const float* data) {
  Impl& m = *m_impl;
  if (m.finished && m.options.sharedPartial.empty())
    throw InternalError("zarr image writer: writeBlock() after finish()");
  const Impl::Level& L = m.levels[0];
  if (x0 < 0 || y0 < 0 || layer0 < 0 || w < 1 || h < 1 || layerCount < 1 || x0 + w > L.width || y0 + h > L.height ||
      layer0 + layerCount > m.depth())
    throw InvalidInputError(fileMessage(m.output, "zarr image: block " + std::to_string(w) + " x " + std::to_string(h) +
                                                      " at (" + std::to_string(x0) + ", " + std::to_string(y0) +
                                                      "), layers " + std::to_string(layer0) + "+" +
                                                      std::to_string(layerCount) + " is outside the image"));
  m.write(0, x0, y0, w, h, layer0, layerCount, data);
}

ZarrWriteResult ZarrImageWriter::finish() {
  Impl& m = *m_impl;
  const bool shared = !m.options.sharedPartial.empty();
  if (m.finished && !shared) throw InternalError("zarr image writer: finish() called twice");
  if (shared) {
    if (m.allPending() > 0)
      throw InvalidInputError(fileMessage(m.partial, "zarr image: " + std::to_string(m.allPending()) +
                                                         " chunks of this writer were left partly written"));
    ZarrWriteResult r;
    r.path = m.partial;
    for (const Impl::Level& L : m.levels) r.levelDims.push_back({L.width, L.height, m.depth()});
    r.chunksWritten = m.chunks.load();
    r.bytesWritten = m.bytes.load();
    r.bytesRaw = r.chunksWritten * m.chunkPixels() * std::size_t(elementSize(m.options.dtype));
    return r;
  }
  // Level 0 complete means every level is: each finished chunk filled its share of the next.
  const Impl::Level& L0 = m.levels[0];
  const auto missing = std::find(L0.done.begin(), L0.done.end(), false);
  if (missing != L0.done.end()) {
    const std::size_t i = std::size_t(missing - L0.done.begin());
    const int c2 = int(i % L0.grid[2]), c1 = int(i / L0.grid[2] % L0.grid[1]), c0 = int(i / L0.grid[2] / L0.grid[1]);
    const std::size_t left = std::size_t(std::count(L0.done.begin(), L0.done.end(), false));
    throw InvalidInputError(fileMessage(
        m.output, "zarr image: " + std::to_string(left) + " of " + std::to_string(L0.done.size()) +
                      " chunks were never completely written (first: layers from " + std::to_string(c0 * m.chunk[0]) +
                      ", pixel (" + std::to_string(c2 * m.chunk[2]) + ", " + std::to_string(c1 * m.chunk[1]) + "))"));
  }
  if (m.allPending() > 0) throw InternalError(fileMessage(m.output, "zarr image: a pyramid level was left incomplete"));
  publishFolder(m.partial, m.output, m.options.overwrite);
  m.finished = true;
  ZarrWriteResult r;
  r.path = m.output;
  for (const Impl::Level& L : m.levels) r.levelDims.push_back({L.width, L.height, m.depth()});
  r.chunksWritten = m.chunks.load();
  r.bytesWritten = m.bytes.load();
  r.bytesRaw = r.chunksWritten * m.chunkPixels() * std::size_t(elementSize(m.options.dtype));
  return r;
}

}  // namespace unfurl::volume
