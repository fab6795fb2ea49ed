// A Zarr array's read chunks: fetched in batches (v3 "sharding_indexed": the shard index first,
// then range reads of the inner chunks), decoded, kept in a byte-bounded LRU with single-flight
// fetches, and gathered into float blocks for the sampler.

#include "zarr_array.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>

#include "unfurl/core/error.hpp"

namespace unfurl::volume::zarr {
namespace {

constexpr std::uint64_t kEntryOverhead = 256;  // bytes counted per cache entry besides its data
constexpr std::uint64_t kEmpty = ~std::uint64_t(0);

std::uint64_t readU64(const std::uint8_t* p, bool bigEndian) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= std::uint64_t(p[bigEndian ? 7 - i : i]) << (8 * i);
  return v;
}

void byteswapInPlace(Bytes& data, int size) {
  for (std::size_t i = 0; i + std::size_t(size) <= data.size(); i += std::size_t(size)) {
    std::reverse(data.begin() + std::ptrdiff_t(i), data.begin() + std::ptrdiff_t(i) + size);
  }
}

std::string coordsText(const std::vector<std::uint64_t>& c) {
  std::string s = "[";
  for (std::size_t i = 0; i < c.size(); ++i) s += (i ? ", " : "") + std::to_string(c[i]);
  return s + "]";
}

// Copies a box of one chunk into out (z fastest), converting to float. Loops run with the
// source's fastest axis innermost.
template <typename T>
void copyBox(const std::uint8_t* base, const std::array<std::int64_t, 3>& srcStride, const std::array<int, 3>& n,
             const std::array<std::int64_t, 3>& dstStride, float* out, float background) {
  const T* src = reinterpret_cast<const T*>(base);
  std::array<int, 3> order{0, 1, 2};  // axes, outermost first
  std::sort(order.begin(), order.end(), [&](int a, int b) { return srcStride[a] > srcStride[b]; });
  const int a0 = order[0], a1 = order[1], a2 = order[2];
  for (int i = 0; i < n[a0]; ++i) {
    for (int j = 0; j < n[a1]; ++j) {
      const T* s = src + i * srcStride[a0] + j * srcStride[a1];
      float* d = out + i * dstStride[a0] + j * dstStride[a1];
      const std::int64_t ss = srcStride[a2], ds = dstStride[a2];
      for (int k = 0; k < n[a2]; ++k) {
        const float v = float(s[k * ss]);
        d[k * ds] = std::isfinite(v) ? v : background;
      }
    }
  }
}

}  // namespace

ZarrArray::ZarrArray(std::shared_ptr<Store> store, std::string arrayPath, ArrayMeta meta, std::array<int, 3> axes,
                     const ChunkCacheOptions& options)
    : m_store(std::move(store)),
      m_path(std::move(arrayPath)),
      m_meta(std::move(meta)),
      m_axes(axes),
      m_cacheBytes(options.cacheBytes) {
  const std::string where = m_store->describe(m_path + (m_meta.zarrFormat == 3 ? "zarr.json" : ".zarray"));
  const std::size_t rank = m_meta.shape.size();
  m_readChunk = m_meta.chunks;
  for (const Codec& c : m_meta.codecs) {
    if (c.kind == Codec::Kind::Sharding) {
      m_sharding = &c;
      m_readChunk = c.innerChunk;
      for (std::size_t i = 0; i < rank; ++i) m_perShard.push_back(m_meta.chunks[i] / c.innerChunk[i]);
      m_innerPerShard = checkedProduct(m_perShard, where + " (inner chunks per shard)", std::uint64_t(1) << 32);
    }
  }
  for (std::size_t i = 0; i < rank; ++i) {
    const bool spatial = int(i) == axes[0] || int(i) == axes[1] || int(i) == axes[2];
    if (!spatial && m_meta.shape[i] != 1) {
      throw InvalidInputError(where + ": axis " + std::to_string(i) + " has size " + std::to_string(m_meta.shape[i]) +
                              "; only x, y, z may be longer than 1");
    }
  }
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t s = m_meta.shape[std::size_t(axes[k])], c = m_readChunk[std::size_t(axes[k])];
    if (s >= (std::uint64_t(1) << 23)) {
      throw InvalidInputError(where + ": " + "xyz"[k] + " extent " + std::to_string(s) + " exceeds 2^23 voxels");
    }
    m_dims[k] = std::int64_t(s);
    m_chunkDims[k] = std::int64_t(std::min<std::uint64_t>(c, std::uint64_t(1) << 31));
    m_gridDims[k] = std::int64_t((s + c - 1) / c);
    if (m_gridDims[k] >= (std::int64_t(1) << 21)) {
      throw InvalidInputError(where + ": " + std::to_string(m_gridDims[k]) + " chunks along " + "xyz"[k] +
                              " exceed 2^21");
    }
  }
  m_chunkBytes = checkedProduct(m_readChunk, where + " (chunk)") * std::uint64_t(m_meta.dtype.size);
  if (m_cacheBytes < m_chunkBytes + kEntryOverhead) {
    throw InvalidInputError(where + ": the chunk cache (" + std::to_string(m_cacheBytes) +
                            " bytes) cannot hold one decoded chunk (" + std::to_string(m_chunkBytes) +
                            " bytes); raise the cache size");
  }
  // The fill value as one native element.
  m_fillPattern.resize(std::size_t(m_meta.dtype.size));
  const double f = m_meta.fill;
  auto put = [&](auto v) { std::memcpy(m_fillPattern.data(), &v, sizeof v); };
  switch (m_meta.dtype.kind) {
    case 'f': m_meta.dtype.size == 4 ? put(float(f)) : put(f); break;
    case 'u':
    case 'b':
      switch (m_meta.dtype.size) {
        case 1: put(std::uint8_t(std::isfinite(f) ? f : 0)); break;
        case 2: put(std::uint16_t(std::isfinite(f) ? f : 0)); break;
        case 4: put(std::uint32_t(std::isfinite(f) ? f : 0)); break;
        default: put(std::uint64_t(std::isfinite(f) ? f : 0)); break;
      }
      break;
    default:
      switch (m_meta.dtype.size) {
        case 1: put(std::int8_t(std::isfinite(f) ? f : 0)); break;
        case 2: put(std::int16_t(std::isfinite(f) ? f : 0)); break;
        case 4: put(std::int32_t(std::isfinite(f) ? f : 0)); break;
        default: put(std::int64_t(std::isfinite(f) ? f : 0)); break;
      }
  }
}

std::uint64_t ZarrArray::packKey(const std::array<std::int64_t, 3>& c) const {
  return std::uint64_t(c[0]) | std::uint64_t(c[1]) << 21 | std::uint64_t(c[2]) << 42;
}

std::vector<std::uint64_t> ZarrArray::arrayCoords(const std::array<std::int64_t, 3>& c) const {
  std::vector<std::uint64_t> a(m_meta.shape.size(), 0);
  for (int k = 0; k < 3; ++k) a[std::size_t(m_axes[k])] = std::uint64_t(c[k]);
  return a;
}

std::string ZarrArray::keyOf(const std::array<std::int64_t, 3>& c) const {
  std::vector<std::uint64_t> a = arrayCoords(c);
  if (m_sharding) {
    for (std::size_t i = 0; i < a.size(); ++i) a[i] /= m_perShard[i];
  }
  return chunkKey(m_meta, m_path, a);
}

ChunkCacheStats ZarrArray::cacheStats() const {
  std::lock_guard lock(m_mutex);
  return m_stats;
}

std::shared_ptr<const ZarrArray::ShardIndex> ZarrArray::shardIndex(const std::string& shardKey,
                                                                   std::optional<Bytes> raw) const {
  // "Sharding codec" / "Binary shard format": per inner chunk (C order) a little-endian (per the
  // index's bytes codec) uint64 offset and nbytes; 2^64-1 twice marks an empty inner chunk;
  // encoded by index_codecs (default bytes + crc32c: 4 trailing bytes, the CRC-32C of the rest).
  auto index = std::make_shared<ShardIndex>();
  if (!raw) {
    index->missing = true;
    return index;
  }
  const std::string where = m_store->describe(shardKey) + " (shard index)";
  bool bigEndian = false, crc = false;
  for (const Codec& c : m_sharding->index) {
    if (c.kind == Codec::Kind::Bytes) bigEndian = c.bigEndian;
    if (c.kind == Codec::Kind::Crc32c) crc = true;
  }
  const std::uint64_t want = 16 * m_innerPerShard + (crc ? 4 : 0);
  if (raw->size() != want) {
    throw InvalidInputError(where + ": " + std::to_string(raw->size()) + " bytes, expected " + std::to_string(want));
  }
  if (crc) {
    const std::size_t body = raw->size() - 4;
    const std::uint8_t* t = raw->data() + body;
    const std::uint32_t stored =
        std::uint32_t(t[0]) | std::uint32_t(t[1]) << 8 | std::uint32_t(t[2]) << 16 | std::uint32_t(t[3]) << 24;
    if (crc32c(raw->data(), body) != stored) throw InvalidInputError(where + ": crc32c mismatch");
  }
  index->entries.resize(2 * m_innerPerShard);
  for (std::uint64_t i = 0; i < 2 * m_innerPerShard; ++i) index->entries[i] = readU64(raw->data() + 8 * i, bigEndian);
  for (std::uint64_t i = 0; i < m_innerPerShard; ++i) {
    const std::uint64_t off = index->entries[2 * i], n = index->entries[2 * i + 1];
    if ((off == kEmpty) != (n == kEmpty) || (off != kEmpty && off > kEmpty - n)) {
      throw InvalidInputError(where + ": entry " + std::to_string(i) + " (offset " + std::to_string(off) + ", nbytes " +
                              std::to_string(n) + ") is invalid");
    }
  }
  return index;
}

std::shared_ptr<const Chunk> ZarrArray::decode(const std::array<std::int64_t, 3>& c, std::optional<Bytes> stored,
                                               const std::string& where) const {
  auto chunk = std::make_shared<Chunk>();
  if (!stored) {  // v2 "Chunks" / v3 "Chunk storage": a missing chunk is the fill value
    chunk->allFill = true;
    return chunk;
  }
  (void)c;
  DecodedChunk d =
      decodeChunk(m_sharding ? m_sharding->inner : m_meta.codecs, std::move(*stored), m_readChunk, m_meta.dtype, where);
  if (d.bigEndian) byteswapInPlace(d.data, m_meta.dtype.size);
  // All fill value: remember without the data.
  const std::size_t es = std::size_t(m_meta.dtype.size);
  bool allFill = true;
  for (std::size_t i = 0; allFill && i < d.data.size(); i += es) {
    allFill = std::memcmp(d.data.data() + i, m_fillPattern.data(), es) == 0;
  }
  chunk->allFill = allFill;
  if (!allFill) {
    chunk->data = std::move(d.data);
    chunk->strides = std::move(d.strides);
  }
  return chunk;
}

void ZarrArray::fetchBatch(const std::vector<std::array<std::int64_t, 3>>& coords,
                           std::vector<std::shared_ptr<const Chunk>>& results,
                           std::vector<std::exception_ptr>& errors) const {
  const std::size_t n = coords.size();
  results.assign(n, nullptr);
  errors.assign(n, nullptr);
  std::vector<std::string> keys(n), where(n);
  std::vector<Request> requests;
  std::vector<std::size_t> requestOf(n, ~std::size_t(0));
  for (std::size_t i = 0; i < n; ++i) keys[i] = keyOf(coords[i]);

  if (!m_sharding) {
    for (std::size_t i = 0; i < n; ++i) {
      where[i] = m_store->describe(keys[i]);
      requestOf[i] = requests.size();
      requests.push_back(Request{keys[i]});
    }
  } else {
    // Shard indices first: the ones not known yet, one request per shard.
    std::map<std::string, std::shared_ptr<const ShardIndex>> indices;
    std::vector<Request> indexRequests;
    {
      std::lock_guard lock(m_mutex);
      for (const std::string& k : keys) {
        const auto it = m_shardIndices.find(k);
        if (it != m_shardIndices.end()) {
          indices[k] = it->second;
        } else if (!indices.count(k)) {
          indices[k] = nullptr;
          bool crc = false;
          for (const Codec& c : m_sharding->index) crc |= c.kind == Codec::Kind::Crc32c;
          const std::uint64_t bytes = 16 * m_innerPerShard + (crc ? 4 : 0);
          indexRequests.push_back(m_sharding->indexAtEnd ? Request{k, Request::Kind::Suffix, 0, bytes}
                                                         : Request{k, Request::Kind::Range, 0, bytes});
        }
      }
    }
    std::exception_ptr indexError;
    if (!indexRequests.empty()) {
      try {
        auto raw = m_store->read(indexRequests);
        for (std::size_t r = 0; r < indexRequests.size(); ++r) {
          indices[indexRequests[r].key] = shardIndex(indexRequests[r].key, std::move(raw[r]));
        }
        std::lock_guard lock(m_mutex);
        // Indices are small (16 bytes per inner chunk); forget them all past a bound.
        if (m_shardIndices.size() * (16 * m_innerPerShard + 64) > m_cacheBytes / 8) m_shardIndices.clear();
        for (const Request& r : indexRequests) m_shardIndices[r.key] = indices[r.key];
      } catch (...) {
        indexError = std::current_exception();
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::vector<std::uint64_t> a = arrayCoords(coords[i]);
      std::uint64_t inner = 0;
      std::vector<std::uint64_t> local(a.size());
      for (std::size_t d = 0; d < a.size(); ++d) {
        local[d] = a[d] % m_perShard[d];
        inner = inner * m_perShard[d] + local[d];
      }
      where[i] = m_store->describe(keys[i]) + " (inner chunk " + coordsText(local) + ")";
      const auto& index = indices[keys[i]];
      if (!index) {
        errors[i] = indexError;
        continue;
      }
      if (index->missing || index->entries[2 * inner] == kEmpty) {
        results[i] = decode(coords[i], std::nullopt, where[i]);
        continue;
      }
      requestOf[i] = requests.size();
      requests.push_back(
          Request{keys[i], Request::Kind::Range, index->entries[2 * inner], index->entries[2 * inner + 1]});
    }
  }
  if (requests.empty()) return;
  std::vector<std::optional<Bytes>> raw;
  try {
    raw = m_store->read(requests);
  } catch (...) {
    // The batch failed as a whole (a store error names its key): every chunk that needed it fails.
    for (std::size_t i = 0; i < n; ++i) {
      if (requestOf[i] != ~std::size_t(0)) errors[i] = std::current_exception();
    }
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (requestOf[i] == ~std::size_t(0)) continue;
    try {
      std::optional<Bytes>& r = raw[requestOf[i]];
      if (m_sharding && !r) throw InvalidInputError(where[i] + ": the shard vanished while being read");
      results[i] = decode(coords[i], std::move(r), where[i]);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  }
}

void ZarrArray::insertReady(std::uint64_t key, std::shared_ptr<const Chunk> chunk) const {
  const std::uint64_t bytes = chunk->data.size() + kEntryOverhead;
  while (!m_lru.empty() && m_stats.bytesHeld + bytes > m_cacheBytes) {
    const auto it = m_ready.find(m_lru.back());
    m_stats.bytesHeld -= it->second.bytes;
    m_ready.erase(it);
    m_lru.pop_back();
    ++m_stats.evictions;
  }
  m_lru.push_front(key);
  m_ready[key] = Ready{std::move(chunk), m_lru.begin(), bytes};
  m_stats.bytesHeld += bytes;
  m_stats.peakBytesHeld = std::max(m_stats.peakBytesHeld, m_stats.bytesHeld);
}

std::shared_ptr<const Chunk> ZarrArray::chunk(const std::array<std::int64_t, 3>& c) const {
  const std::uint64_t key = packKey(c);
  std::shared_ptr<Pending> pending;
  {
    std::unique_lock lock(m_mutex);
    if (const auto it = m_ready.find(key); it != m_ready.end()) {
      m_lru.splice(m_lru.begin(), m_lru, it->second.lru);
      ++m_stats.hits;
      return it->second.chunk;
    }
    if (const auto it = m_loading.find(key); it != m_loading.end()) {
      // Single flight: wait for the thread fetching it.
      const std::shared_ptr<Pending> p = it->second;
      ++m_stats.waits;
      m_done.wait(lock, [&] { return p->done; });
      if (p->error) std::rethrow_exception(p->error);
      return p->chunk;
    }
    pending = std::make_shared<Pending>();
    m_loading[key] = pending;
  }
  const std::vector<std::array<std::int64_t, 3>> coords{c};
  std::vector<std::shared_ptr<const Chunk>> results;
  std::vector<std::exception_ptr> errors;
  try {
    fetchBatch(coords, results, errors);
  } catch (...) {
    errors.assign(1, std::current_exception());
    results.assign(1, nullptr);
  }
  {
    std::lock_guard lock(m_mutex);
    m_loading.erase(key);
    ++m_stats.misses;
    pending->done = true;
    pending->error = errors[0];
    pending->chunk = results[0];
    if (results[0]) {
      if (results[0]->allFill) ++m_stats.fillChunks;
      insertReady(key, results[0]);
    }
  }
  m_done.notify_all();
  if (errors[0]) std::rethrow_exception(errors[0]);
  return results[0];
}

void ZarrArray::prefetch(std::span<const std::array<std::int64_t, 3>> coords) const {
  std::vector<std::array<std::int64_t, 3>> todo;
  std::vector<std::shared_ptr<Pending>> pendings;
  {
    std::lock_guard lock(m_mutex);
    for (const auto& c : coords) {
      bool inRange = true;
      for (int k = 0; k < 3; ++k) inRange &= c[k] >= 0 && c[k] < m_gridDims[k];
      if (!inRange) continue;
      const std::uint64_t key = packKey(c);
      if (m_ready.count(key) || m_loading.count(key)) continue;
      auto p = std::make_shared<Pending>();
      m_loading[key] = p;
      todo.push_back(c);
      pendings.push_back(p);
    }
  }
  if (todo.empty()) return;
  std::vector<std::shared_ptr<const Chunk>> results;
  std::vector<std::exception_ptr> errors;
  try {
    fetchBatch(todo, results, errors);
  } catch (...) {
    results.assign(todo.size(), nullptr);
    errors.assign(todo.size(), std::current_exception());
  }
  std::exception_ptr first;
  {
    std::lock_guard lock(m_mutex);
    for (std::size_t i = 0; i < todo.size(); ++i) {
      const std::uint64_t key = packKey(todo[i]);
      m_loading.erase(key);
      ++m_stats.misses;
      pendings[i]->done = true;
      pendings[i]->error = errors[i];
      pendings[i]->chunk = results[i];
      if (results[i]) {
        if (results[i]->allFill) ++m_stats.fillChunks;
        insertReady(key, results[i]);
      }
      if (errors[i] && !first) first = errors[i];
    }
  }
  m_done.notify_all();
  if (first) std::rethrow_exception(first);
}

void ZarrArray::gather(int x0, int y0, int z0, int nx, int ny, int nz, float* out, float background,
                       ChunkRefs& refs) const {
  const std::array<int, 3> lo{x0, y0, z0}, n{nx, ny, nz};
  const std::array<std::int64_t, 3> dstStride{std::int64_t(ny) * nz, nz, 1};
  bool inside = true;
  for (int k = 0; k < 3; ++k) inside &= lo[k] >= 0 && std::int64_t(lo[k]) + n[k] <= m_dims[k];
  if (!inside) std::fill(out, out + std::ptrdiff_t(nx) * ny * nz, background);
  // The part of the box inside the array, chunk by chunk.
  std::array<std::int64_t, 3> a{}, b{};
  for (int k = 0; k < 3; ++k) {
    a[k] = std::max<std::int64_t>(lo[k], 0);
    b[k] = std::min<std::int64_t>(std::int64_t(lo[k]) + n[k], m_dims[k]);
    if (a[k] >= b[k]) return;
  }
  const double f = m_meta.fill;
  const float fill = std::isfinite(float(f)) ? float(f) : background;
  std::array<std::int64_t, 3> c{};
  for (c[0] = a[0] / m_chunkDims[0]; c[0] * m_chunkDims[0] < b[0]; ++c[0]) {
    for (c[1] = a[1] / m_chunkDims[1]; c[1] * m_chunkDims[1] < b[1]; ++c[1]) {
      for (c[2] = a[2] / m_chunkDims[2]; c[2] * m_chunkDims[2] < b[2]; ++c[2]) {
        std::array<std::int64_t, 3> s{}, e{};  // the box part in this chunk (absolute voxels)
        for (int k = 0; k < 3; ++k) {
          s[k] = std::max(a[k], c[k] * m_chunkDims[k]);
          e[k] = std::min(b[k], (c[k] + 1) * m_chunkDims[k]);
        }
        const std::uint64_t key = packKey(c);
        std::shared_ptr<const Chunk> ch;
        for (int r = 0; r < ChunkRefs::kSize; ++r) {
          if (refs.keys[r] == key) ch = refs.chunks[r];
        }
        if (!ch) {
          ch = chunk(c);
          refs.keys[refs.next] = key;
          refs.chunks[refs.next] = ch;
          refs.next = (refs.next + 1) % ChunkRefs::kSize;
        }
        const std::array<int, 3> m{int(e[0] - s[0]), int(e[1] - s[1]), int(e[2] - s[2])};
        float* dst = out + (s[0] - lo[0]) * dstStride[0] + (s[1] - lo[1]) * dstStride[1] + (s[2] - lo[2]);
        if (ch->allFill) {
          for (int i = 0; i < m[0]; ++i) {
            for (int j = 0; j < m[1]; ++j) std::fill_n(dst + i * dstStride[0] + j * dstStride[1], m[2], fill);
          }
          continue;
        }
        std::array<std::int64_t, 3> srcStride{};
        std::int64_t offset = 0;
        for (int k = 0; k < 3; ++k) {
          srcStride[k] = std::int64_t(ch->strides[std::size_t(m_axes[k])]);
          offset += (s[k] - c[k] * m_chunkDims[k]) * srcStride[k];
        }
        const std::uint8_t* base = ch->data.data() + offset * m_meta.dtype.size;
        const DataType& t = m_meta.dtype;
        if (t.kind == 'f') {
          t.size == 4 ? copyBox<float>(base, srcStride, m, dstStride, dst, background)
                      : copyBox<double>(base, srcStride, m, dstStride, dst, background);
        } else if (t.kind == 'u' || t.kind == 'b') {
          switch (t.size) {
            case 1: copyBox<std::uint8_t>(base, srcStride, m, dstStride, dst, background); break;
            case 2: copyBox<std::uint16_t>(base, srcStride, m, dstStride, dst, background); break;
            case 4: copyBox<std::uint32_t>(base, srcStride, m, dstStride, dst, background); break;
            default: copyBox<std::uint64_t>(base, srcStride, m, dstStride, dst, background); break;
          }
        } else {
          switch (t.size) {
            case 1: copyBox<std::int8_t>(base, srcStride, m, dstStride, dst, background); break;
            case 2: copyBox<std::int16_t>(base, srcStride, m, dstStride, dst, background); break;
            case 4: copyBox<std::int32_t>(base, srcStride, m, dstStride, dst, background); break;
            default: copyBox<std::int64_t>(base, srcStride, m, dstStride, dst, background); break;
          }
        }
      }
    }
  }
}

}  // namespace unfurl::volume::zarr
