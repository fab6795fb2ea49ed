// OME-Zarr image writer (render outputs): one 2-D image (y, x) or a layer stack (z, y, x), fed in
// blocks; a chunk is encoded and written as soon as every one of its pixels is in.

#include <algorithm>
#include <atomic>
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
    std::size_t count = 0;           // pixels written (inside the image)
  };

  fs::path output, partial;
  ZarrImageOptions options;
  int width = 0, height = 0, layers = 0;  // layers 0: a 2-D image
  std::array<int, 3> chunk{};             // layers, y, x (layers 1 for an image)
  std::array<int, 3> grid{};              // chunks per axis
  std::mutex mutex;
  std::map<std::size_t, Pending> pending;
  std::vector<bool> done;
  std::atomic<std::uint64_t> bytes{0}, chunks{0};
  bool finished = false;

  int depth() const { return std::max(layers, 1); }
  std::size_t chunkPixels() const { return std::size_t(chunk[0]) * chunk[1] * chunk[2]; }
  // Pixels of chunk (c0, c1, c2) inside the image.
  std::size_t validPixels(int c0, int c1, int c2) const {
    return std::size_t(std::min(chunk[0], depth() - c0 * chunk[0])) * std::min(chunk[1], height - c1 * chunk[1]) *
           std::min(chunk[2], width - c2 * chunk[2]);
  }
  fs::path chunkPath(int c0, int c1, int c2) const {
    fs::path p = partial / "0";
    if (layers > 0) p /= std::to_string(c0);
    return p / std::to_string(c1) / std::to_string(c2);
  }
};

ZarrImageWriter::ZarrImageWriter(const fs::path& output, int width, int height, int layers,
                                 const ZarrImageOptions& options)
    : m_impl(std::make_unique<Impl>()) {
  Impl& m = *m_impl;
  m.output = output, m.options = options, m.width = width, m.height = height, m.layers = layers;
  if (width < 1 || height < 1 || layers < 0)
    throw InvalidInputError(fileMessage(output, "zarr image: the size must be at least 1 x 1 pixels"));
  m.chunk = {layers > 0 ? std::clamp(options.chunks[0], 1, layers) : 1, options.chunks[1], options.chunks[2]};
  for (int a = 1; a < 3; ++a)
    if (m.chunk[a] < 1 || m.chunk[a] > 65536)
      throw InvalidInputError(
          fileMessage(output, "zarr image: chunk sizes must be 1-65536, got " + std::to_string(m.chunk[a])));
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
  m.grid = {(m.depth() + m.chunk[0] - 1) / m.chunk[0], (height + m.chunk[1] - 1) / m.chunk[1],
            (width + m.chunk[2] - 1) / m.chunk[2]};
  m.done.assign(std::size_t(m.grid[0]) * m.grid[1] * m.grid[2], false);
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
  fs::create_directories(m.partial / "0", ec);
  if (ec) throw IoError(fileMessage(m.partial, "cannot create the folder: " + ec.message()));
  if (shared) m.finished = true;  // the folder outlives this writer
  try {
    writeJson(m.partial / ".zgroup", {{"zarr_format", 2}});
    Json shape = layers > 0 ? Json{layers, height, width} : Json{height, width};
    Json chunks = layers > 0 ? Json{m.chunk[0], m.chunk[1], m.chunk[2]} : Json{m.chunk[1], m.chunk[2]};
    writeJson(m.partial / "0" / ".zarray", {{"zarr_format", 2},
                                            {"shape", shape},
                                            {"chunks", chunks},
                                            {"dtype", numpyDtype(options.dtype)},
                                            {"compressor", compressorJson(options.compression)},
                                            {"fill_value", 0},
                                            {"order", "C"},
                                            {"filters", nullptr},
                                            {"dimension_separator", "/"}});
    Json axes = Json::array();
    Json scale = Json::array();
    if (layers > 0) {
      axes.push_back({{"name", "z"}, {"type", "space"}, {"unit", "micrometer"}});
      scale.push_back(options.layerSpacingUm);
    }
    for (const char* a : {"y", "x"}) {
      axes.push_back({{"name", a}, {"type", "space"}, {"unit", "micrometer"}});
      scale.push_back(options.pixelSizeUm);
    }
    Json multiscale = {
        {"version", "0.4"},
        {"name", options.name.empty() ? output.stem().string() : options.name},
        {"axes", axes},
        {"datasets",
         Json::array(
             {{{"path", "0"}, {"coordinateTransformations", Json::array({{{"type", "scale"}, {"scale", scale}}})}}})}};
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
  if (x0 < 0 || y0 < 0 || layer0 < 0 || w < 1 || h < 1 || layerCount < 1 || x0 + w > m.width || y0 + h > m.height ||
      layer0 + layerCount > m.depth())
    throw InvalidInputError(fileMessage(m.output, "zarr image: block " + std::to_string(w) + " x " + std::to_string(h) +
                                                      " at (" + std::to_string(x0) + ", " + std::to_string(y0) +
                                                      "), layers " + std::to_string(layer0) + "+" +
                                                      std::to_string(layerCount) + " is outside the image"));
  const std::size_t es = std::size_t(elementSize(m.options.dtype));
  const auto& c = m.chunk;
  for (int c0 = layer0 / c[0]; c0 <= (layer0 + layerCount - 1) / c[0]; ++c0)
    for (int c1 = y0 / c[1]; c1 <= (y0 + h - 1) / c[1]; ++c1)
      for (int c2 = x0 / c[2]; c2 <= (x0 + w - 1) / c[2]; ++c2) {
        const std::size_t index = (std::size_t(c0) * m.grid[1] + c1) * m.grid[2] + c2;
        Impl::Pending complete;
        {
          std::lock_guard lock(m.mutex);
          if (m.done[index])
            throw InvalidInputError(fileMessage(
                m.output,
                "zarr image: a pixel of chunk " + m.chunkPath(c0, c1, c2).filename().string() + " was written twice"));
          Impl::Pending& p = m.pending[index];
          if (p.data.empty()) {
            p.data.assign(m.chunkPixels() * es, 0);
            p.written.assign(m.chunkPixels(), false);
          }
          const int l0 = std::max(layer0, c0 * c[0]), l1 = std::min(layer0 + layerCount, (c0 + 1) * c[0]);
          const int ya = std::max(y0, c1 * c[1]), yb = std::min(y0 + h, (c1 + 1) * c[1]);
          const int xa = std::max(x0, c2 * c[2]), xb = std::min(x0 + w, (c2 + 1) * c[2]);
          for (int l = l0; l < l1; ++l)
            for (int y = ya; y < yb; ++y)
              for (int x = xa; x < xb; ++x) {
                const std::size_t q = (std::size_t(l - c0 * c[0]) * c[1] + (y - c1 * c[1])) * c[2] + (x - c2 * c[2]);
                if (p.written[q])
                  throw InvalidInputError(fileMessage(m.output, "zarr image: pixel (" + std::to_string(x) + ", " +
                                                                    std::to_string(y) + ") of layer " +
                                                                    std::to_string(l) + " was written twice"));
                p.written[q] = true;
                ++p.count;
                const float v = data[(std::size_t(l - layer0) * h + (y - y0)) * w + (x - x0)];
                storeValue(&p.data[q * es], quantize(v, m.options.dtype), m.options.dtype);
              }
          if (p.count == m.validPixels(c0, c1, c2)) {
            complete = std::move(p);
            m.pending.erase(index);
            m.done[index] = true;
          }
        }
        if (!complete.data.empty()) {
          std::error_code ec;
          fs::create_directories(m.chunkPath(c0, c1, c2).parent_path(), ec);
          m.bytes += writeChunk(m.chunkPath(c0, c1, c2), m.options.compression, es, complete.data);
          ++m.chunks;
        }
      }
}

ZarrWriteResult ZarrImageWriter::finish() {
  Impl& m = *m_impl;
  const bool shared = !m.options.sharedPartial.empty();
  if (m.finished && !shared) throw InternalError("zarr image writer: finish() called twice");
  if (shared) {
    if (!m.pending.empty())
      throw InvalidInputError(fileMessage(m.partial, "zarr image: " + std::to_string(m.pending.size()) +
                                                         " chunks of this writer were left partly written"));
    ZarrWriteResult r;
    r.path = m.partial;
    r.levelDims.push_back({m.width, m.height, m.depth()});
    r.chunksWritten = m.chunks.load();
    r.bytesWritten = m.bytes.load();
    r.bytesRaw = r.chunksWritten * m.chunkPixels() * std::size_t(elementSize(m.options.dtype));
    return r;
  }
  const auto missing = std::find(m.done.begin(), m.done.end(), false);
  if (missing != m.done.end()) {
    const std::size_t i = std::size_t(missing - m.done.begin());
    const int c2 = int(i % m.grid[2]), c1 = int(i / m.grid[2] % m.grid[1]), c0 = int(i / m.grid[2] / m.grid[1]);
    const std::size_t left = std::size_t(std::count(m.done.begin(), m.done.end(), false));
    throw InvalidInputError(fileMessage(
        m.output, "zarr image: " + std::to_string(left) + " of " + std::to_string(m.done.size()) +
                      " chunks were never completely written (first: layers from " + std::to_string(c0 * m.chunk[0]) +
                      ", pixel (" + std::to_string(c2 * m.chunk[2]) + ", " + std::to_string(c1 * m.chunk[1]) + "))"));
  }
  publishFolder(m.partial, m.output, m.options.overwrite);
  m.finished = true;
  ZarrWriteResult r;
  r.path = m.output;
  r.levelDims.push_back({m.width, m.height, m.depth()});
  r.chunksWritten = m.chunks.load();
  r.bytesWritten = m.bytes.load();
  r.bytesRaw = r.chunksWritten * m.chunkPixels() * std::size_t(elementSize(m.options.dtype));
  return r;
}

}  // namespace unfurl::volume
