// OME-Zarr writer (Zarr v2 storage spec; OME-NGFF 0.4 "multiscales"): a pyramid of 2×2×2 means,
// streamed one chunk-deep slab per level, Blosc-compressed chunks (or raw), every file written to
// a temporary name and renamed, the whole store built in OUT.partial-XXXX and renamed at the end.

#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "unfurl/core/error.hpp"
#include "unfurl/volume/zarr_write.hpp"
#include "zarr_write_support.hpp"

namespace unfurl::volume {

namespace fs = std::filesystem;
using Json = nlohmann::json;

ZarrDtype zarrDtypeFromName(const std::string& name) {
  if (name == "uint8") return ZarrDtype::UInt8;
  if (name == "uint16") return ZarrDtype::UInt16;
  if (name == "float32") return ZarrDtype::Float32;
  throw InvalidInputError("zarr dtype '" + name + "': expected uint8, uint16 or float32");
}

const char* zarrDtypeName(ZarrDtype dtype) {
  switch (dtype) {
    case ZarrDtype::UInt8: return "uint8";
    case ZarrDtype::UInt16: return "uint16";
    case ZarrDtype::Float32: return "float32";
  }
  return "?";
}

ZarrCompression parseZarrCompression(const std::string& text) {
  ZarrCompression c;
  std::vector<std::string> parts;
  for (std::size_t begin = 0;;) {
    const auto end = text.find(':', begin);
    parts.push_back(text.substr(begin, end == std::string::npos ? std::string::npos : end - begin));
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  if (parts.size() > 3) throw InvalidInputError("--compressor '" + text + "': expected codec[:level[:shuffle]]");
  c.codec = parts[0];
  static const char* kCodecs[] = {"none", "zstd", "lz4", "lz4hc", "zlib", "blosclz"};
  if (std::find(std::begin(kCodecs), std::end(kCodecs), c.codec) == std::end(kCodecs))
    throw InvalidInputError("--compressor '" + text + "': codec '" + c.codec +
                            "' is not one of none, zstd, lz4, lz4hc, zlib, blosclz");
  if (parts.size() > 1) {
    char* end = nullptr;
    const long level = std::strtol(parts[1].c_str(), &end, 10);
    if (parts[1].empty() || *end || level < 0 || level > 9)
      throw InvalidInputError("--compressor '" + text + "': level '" + parts[1] + "' is not 0-9");
    c.level = int(level);
  }
  if (parts.size() > 2) {
    c.shuffle = parts[2];
    if (c.shuffle != "none" && c.shuffle != "byte" && c.shuffle != "bit")
      throw InvalidInputError("--compressor '" + text + "': shuffle '" + c.shuffle + "' is not none, byte or bit");
  }
  return c;
}

using namespace detail;

struct ZarrVolumeWriter::Impl {
  struct Level {
    std::array<int, 3> dims{};       // x, y, z
    std::vector<std::uint8_t> slab;  // chunkZ slices of the dtype
    int slabSlices = 0;
    int slabIndex = 0;  // z chunk index of the slab
    int slicesIn = 0;
    std::vector<double> sum;  // of the next level's slice (2×2 blocks of up to 2 slices)
    int sumSlices = 0;
  };

  fs::path output, partial;
  ZarrVolumeOptions options;
  std::vector<Level> levels;
  std::vector<float> nextSlice;  // scratch
  ZarrWriteResult result;
  std::atomic<std::uint64_t> bytesWritten{0};
  bool finished = false;

  std::size_t chunkBytes() const {
    return std::size_t(options.chunks[0]) * std::size_t(options.chunks[1]) * std::size_t(options.chunks[2]) *
           std::size_t(elementSize(options.dtype));
  }

  void writeMetadata() {
    writeJson(partial / ".zgroup", {{"zarr_format", 2}});
    Json datasets = Json::array();
    for (std::size_t k = 0; k < levels.size(); ++k) {
      const double f = double(1u << k);
      const double s = options.voxelSizeUm * f;
      // A level-k voxel is the mean of 2^k level-0 voxels per axis: its centre sits at
      // (2^k − 1) / 2 level-0 voxels from theirs.
      // The store's first voxel sits at indexOrigin (axes z, y, x).
      const double t = options.voxelSizeUm * (f - 1.0) / 2.0;
      const auto& o = options.indexOrigin;
      const double v = options.voxelSizeUm;
      Json transforms = Json::array({{{"type", "scale"}, {"scale", {s, s, s}}}});
      if (k > 0 || o != std::array<int, 3>{0, 0, 0})
        transforms.push_back({{"type", "translation"}, {"translation", {o[2] * v + t, o[1] * v + t, o[0] * v + t}}});
      datasets.push_back({{"path", std::to_string(k)}, {"coordinateTransformations", transforms}});
      const auto& d = levels[k].dims;
      fs::create_directories(partial / std::to_string(k));
      writeJson(partial / std::to_string(k) / ".zarray",
                zarrayJson({d[2], d[1], d[0]}, {options.chunks[0], options.chunks[1], options.chunks[2]}, options.dtype,
                           options.compression));
      writeJson(partial / std::to_string(k) / ".zattrs", Json::object());
    }
    Json axes = Json::array();
    for (const char* a : {"z", "y", "x"}) axes.push_back({{"name", a}, {"type", "space"}, {"unit", "micrometer"}});
    Json multiscale = {
        {"version", "0.4"}, {"name", options.name.empty() ? output.stem().string() : options.name},
        {"axes", axes},     {"datasets", datasets},
        {"type", "mean"},   {"metadata", {{"method", "unfurl 2x2x2 mean (integers rounded to nearest)"}}}};
    writeJson(partial / ".zattrs", {{"multiscales", Json::array({multiscale})}});
  }

  // Writes the slab of level k as chunks (z chunk index slabIndex), in parallel over (y, x).
  void flush(std::size_t k) {
    Level& L = levels[k];
    if (L.slabSlices == 0) return;
    const int cy = options.chunks[1], cx = options.chunks[2];
    const int W = L.dims[0], H = L.dims[1];
    const int ny = (H + cy - 1) / cy, nx = (W + cx - 1) / cx;
    const std::size_t es = std::size_t(elementSize(options.dtype));
    const fs::path zdir = partial / std::to_string(k) / std::to_string(L.slabIndex);
    for (int j = 0; j < ny; ++j) fs::create_directories(zdir / std::to_string(j));
    tbb::parallel_for(0, ny * nx, [&](int c) {
      const int j = c / nx, i = c % nx;
      std::vector<std::uint8_t> chunk(chunkBytes(), 0);  // edge chunks whole, padded with 0
      const int x0 = i * cx, y0 = j * cy;
      const int w = std::min(cx, W - x0), h = std::min(cy, H - y0);
      for (int z = 0; z < L.slabSlices; ++z)
        for (int y = 0; y < h; ++y)
          std::memcpy(&chunk[((std::size_t(z) * cy + y) * cx) * es],
                      &L.slab[((std::size_t(z) * H + (y0 + y)) * W + x0) * es], std::size_t(w) * es);
      bytesWritten += writeChunk(zdir / std::to_string(j) / std::to_string(i), options.compression, es, chunk);
    });
    result.chunksWritten += std::uint64_t(ny) * std::uint64_t(nx);
    result.bytesRaw += std::uint64_t(ny) * std::uint64_t(nx) * chunkBytes();
    L.slabIndex++;
    L.slabSlices = 0;
    std::fill(L.slab.begin(), L.slab.end(), 0);
  }

  void add(std::size_t k, const float* slice) {
    Level& L = levels[k];
    if (L.slicesIn >= L.dims[2])
      throw InvalidInputError("zarr writer: more slices than the declared depth " + std::to_string(L.dims[2]));
    const int W = L.dims[0], H = L.dims[1];
    const std::size_t es = std::size_t(elementSize(options.dtype));
    const bool next = k + 1 < levels.size();
    const int W2 = (W + 1) / 2;
    std::uint8_t* row = &L.slab[std::size_t(L.slabSlices) * H * W * es];
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const std::size_t p = std::size_t(y) * W + x;
        const float q = quantize(slice[p], options.dtype);
        storeValue(row + p * es, q, options.dtype);
        if (next) L.sum[std::size_t(y / 2) * W2 + std::size_t(x / 2)] += double(q);
      }
    }
    L.slabSlices++;
    L.slicesIn++;
    const bool last = L.slicesIn == L.dims[2];
    if (L.slabSlices == options.chunks[0] || last) flush(k);
    if (!next) return;
    L.sumSlices++;
    if (L.sumSlices == 2 || last) {
      const int H2 = (H + 1) / 2;
      std::vector<float> down(std::size_t(W2) * H2);
      for (int y = 0; y < H2; ++y) {
        const int ny = std::min(2, H - 2 * y);
        for (int x = 0; x < W2; ++x) {
          const int nx = std::min(2, W - 2 * x);
          const std::size_t p = std::size_t(y) * W2 + x;
          down[p] = float(L.sum[p] / double(nx * ny * L.sumSlices));
        }
      }
      std::fill(L.sum.begin(), L.sum.end(), 0.0);
      L.sumSlices = 0;
      add(k + 1, down.data());
    }
  }
};

ZarrVolumeWriter::ZarrVolumeWriter(const fs::path& output, std::array<int, 3> dims, const ZarrVolumeOptions& options)
    : m_impl(std::make_unique<Impl>()) {
  Impl& m = *m_impl;
  m.output = output;
  m.options = options;
  for (int a = 0; a < 3; ++a) {
    if (dims[a] < 1) throw InvalidInputError(fileMessage(output, "zarr writer: every dimension must be ≥ 1"));
    if (options.chunks[a] < 1 || options.chunks[a] > 4096)
      throw InvalidInputError(
          fileMessage(output, "zarr writer: chunk sizes must be 1-4096, got " + std::to_string(options.chunks[a])));
  }
  if (options.levels < 1 || options.levels > 16)
    throw InvalidInputError(
        fileMessage(output, "zarr writer: levels must be 1-16, got " + std::to_string(options.levels)));
  if (m.chunkBytes() > (std::size_t(1) << 30))
    throw InvalidInputError(fileMessage(
        output, "zarr writer: a chunk of " + std::to_string(m.chunkBytes()) + " bytes is larger than the 1 GiB limit"));
  if (!(options.voxelSizeUm > 0.0)) throw InvalidInputError("zarr writer: the voxel size must be positive");
  parseZarrCompression(options.compression.codec + ":" + std::to_string(options.compression.level) + ":" +
                       options.compression.shuffle);  // validates
  std::error_code ec;
  if (fs::exists(output, ec) && !options.overwrite)
    throw IoError(fileMessage(output, "already exists (remove it, or replace it with --overwrite)"));
  for (int k = 0; k < options.levels; ++k) {
    Impl::Level L;
    for (int a = 0; a < 3; ++a) L.dims[a] = std::max(1, (dims[a] + (1 << k) - 1) >> k);
    if (k > 0 && L.dims == m.levels.back().dims) break;  // nothing left to halve
    const std::size_t es = std::size_t(elementSize(options.dtype));
    L.slab.assign(std::size_t(options.chunks[0]) * L.dims[1] * L.dims[0] * es, 0);
    if (k + 1 < options.levels) L.sum.assign(std::size_t((L.dims[0] + 1) / 2) * ((L.dims[1] + 1) / 2), 0.0);
    m.levels.push_back(std::move(L));
    m.result.levelDims.push_back(m.levels.back().dims);
  }
  if (!m.levels.empty() && m.levels.size() < std::size_t(options.levels)) m.levels.back().sum.clear();
  fs::path partial = output;
  partial += ".partial-" + randomSuffix();
  m.partial = partial;
  fs::create_directories(m.partial, ec);
  if (ec) throw IoError(fileMessage(m.partial, "cannot create the folder: " + ec.message()));
  try {
    m.writeMetadata();
  } catch (...) {
    fs::remove_all(m.partial, ec);
    throw;
  }
}

ZarrVolumeWriter::~ZarrVolumeWriter() {
  if (m_impl && !m_impl->finished) {
    std::error_code ec;
    fs::remove_all(m_impl->partial, ec);
  }
}

void ZarrVolumeWriter::addSlice(const float* slice) {
  if (m_impl->finished) throw InternalError("zarr writer: addSlice() after finish()");
  m_impl->add(0, slice);
}

ZarrWriteResult ZarrVolumeWriter::finish() {
  Impl& m = *m_impl;
  if (m.finished) throw InternalError("zarr writer: finish() called twice");
  for (const auto& L : m.levels)
    if (L.slicesIn != L.dims[2])
      throw InvalidInputError(fileMessage(m.output, "zarr writer: " + std::to_string(m.levels[0].slicesIn) +
                                                        " slices given, the volume has " +
                                                        std::to_string(m.levels[0].dims[2])));
  publishFolder(m.partial, m.output, m.options.overwrite);
  m.finished = true;
  m.result.path = m.output;
  m.result.indexOrigin = m.options.indexOrigin;
  m.result.bytesWritten = m.bytesWritten.load();
  return m.result;
}

}  // namespace unfurl::volume
