#pragma once
// Internal: one Zarr array seen as a 3-D scalar volume (x, y, z), its chunks decoded through a
// shared, byte-bounded LRU cache with single-flight fetches. No OpenVDB here: the sampler
// (sampler.cpp) reads values through ZarrArray::gather.
//
// Chunk cache ("read chunks": a chunk, or an inner chunk of a shard):
//   - bounded by ChunkCacheOptions::cacheBytes (decoded bytes + a fixed per-entry overhead); the
//     least recently used chunks are evicted first. Samplers keep references to at most
//     ChunkRefs::kSize chunks each, which may outlive their eviction (memory in flight);
//   - one fetch per chunk however many threads want it: a thread asking for a chunk that another
//     thread is fetching waits for that fetch (and sees its error, if it fails);
//   - chunks that are missing or hold only the fill value are remembered without their data;
//   - prefetch(coords) fetches a batch with one Store::read (a remote store runs them in parallel).

#include <array>
#include <condition_variable>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <span>
#include <unordered_map>

#include "zarr_format.hpp"

namespace unfurl::volume::zarr {

struct ChunkCacheOptions {
  std::size_t cacheBytes = std::size_t(512) << 20;  ///< bound on decoded chunk bytes held
};

struct ChunkCacheStats {
  std::uint64_t hits = 0;        ///< lookups answered from the cache
  std::uint64_t misses = 0;      ///< chunks fetched and decoded
  std::uint64_t waits = 0;       ///< lookups that waited for another thread's fetch
  std::uint64_t fillChunks = 0;  ///< fetched chunks that were missing or all fill value
  std::uint64_t evictions = 0;
  std::uint64_t bytesHeld = 0;  ///< now
  std::uint64_t peakBytesHeld = 0;
};

/// A decoded read chunk in the array's native element type, native byte order. Element at local
/// array coordinates c lies at data[Σ cᵢ·strides[i]] (elements). allFill: no data, every element
/// is the fill value.
struct Chunk {
  Bytes data;
  std::vector<std::uint64_t> strides;
  bool allFill = false;
};

/// Per-sampler references to recently used chunks (no lock needed to reuse them).
struct ChunkRefs {
  static constexpr int kSize = 4;
  std::array<std::uint64_t, kSize> keys{~std::uint64_t(0), ~std::uint64_t(0), ~std::uint64_t(0), ~std::uint64_t(0)};
  std::array<std::shared_ptr<const Chunk>, kSize> chunks;
  int next = 0;
};

class ZarrArray {
public:
  /// axes[0..2]: the array axes that are x, y, z. Every other axis must have size 1.
  /// \throw InvalidInputError naming the store when the layout cannot be read.
  ZarrArray(std::shared_ptr<Store> store, std::string arrayPath, ArrayMeta meta, std::array<int, 3> axes,
            const ChunkCacheOptions& options);

  const ArrayMeta& meta() const noexcept { return m_meta; }
  /// Extent along x, y, z (voxels) and the read-chunk edge along x, y, z.
  const std::array<std::int64_t, 3>& dims() const noexcept { return m_dims; }
  const std::array<std::int64_t, 3>& chunkDims() const noexcept { return m_chunkDims; }
  std::string describe(const std::string& key) const { return m_store->describe(key); }
  Store& store() const noexcept { return *m_store; }
  std::size_t cacheBytes() const noexcept { return m_cacheBytes; }
  std::uint64_t chunkBytes() const noexcept { return m_chunkBytes; }

  /// The decoded read chunk at chunk coordinates (x, y, z) (in range). Single-flight.
  /// \throw InvalidInputError / IoError naming the store and the chunk key.
  std::shared_ptr<const Chunk> chunk(const std::array<std::int64_t, 3>& c) const;
  /// Fetches the listed chunks not cached yet in one batch (out-of-range coordinates are ignored);
  /// throws the first error after every chunk of the batch has been settled.
  void prefetch(std::span<const std::array<std::int64_t, 3>> coords) const;

  /// Values of voxels [x0, x0+nx) × [y0, y0+ny) × [z0, z0+nz), z fastest, as float; voxels
  /// outside the array and non-finite values read as `background`.
  void gather(int x0, int y0, int z0, int nx, int ny, int nz, float* out, float background, ChunkRefs& refs) const;

  ChunkCacheStats cacheStats() const;
  /// The store key of the chunk (or the shard) holding read chunk c.
  std::string keyOf(const std::array<std::int64_t, 3>& c) const;

private:
  struct Pending {
    bool done = false;
    std::exception_ptr error;
    std::shared_ptr<const Chunk> chunk;
  };
  struct Ready {
    std::shared_ptr<const Chunk> chunk;
    std::list<std::uint64_t>::iterator lru;
    std::uint64_t bytes;
  };
  struct ShardIndex {
    std::vector<std::uint64_t> entries;  // offset, nbytes per inner chunk (C order); empty: no shard
    bool missing = false;
  };

  std::uint64_t packKey(const std::array<std::int64_t, 3>& c) const;
  std::vector<std::uint64_t> arrayCoords(const std::array<std::int64_t, 3>& c) const;
  /// Fetches and decodes a batch (no cache lock held); results[i] or errors[i].
  void fetchBatch(const std::vector<std::array<std::int64_t, 3>>& coords,
                  std::vector<std::shared_ptr<const Chunk>>& results, std::vector<std::exception_ptr>& errors) const;
  std::shared_ptr<const Chunk> decode(const std::array<std::int64_t, 3>& c, std::optional<Bytes> stored,
                                      const std::string& where) const;
  std::shared_ptr<const ShardIndex> shardIndex(const std::string& shardKey, std::optional<Bytes> raw) const;
  void insertReady(std::uint64_t key, std::shared_ptr<const Chunk> chunk) const;  // lock held

  std::shared_ptr<Store> m_store;
  std::string m_path;  // "" or "0/"
  ArrayMeta m_meta;
  std::array<int, 3> m_axes;
  std::array<std::int64_t, 3> m_dims{}, m_chunkDims{}, m_gridDims{};
  std::vector<std::uint64_t> m_readChunk;  // per array axis
  const Codec* m_sharding = nullptr;       // inside m_meta.codecs
  std::vector<std::uint64_t> m_perShard;   // inner chunks per shard, per array axis
  std::uint64_t m_innerPerShard = 1;
  std::uint64_t m_chunkBytes = 0;
  Bytes m_fillPattern;  // one element holding the fill value, native order
  std::size_t m_cacheBytes;

  mutable std::mutex m_mutex;
  mutable std::condition_variable m_done;
  mutable std::unordered_map<std::uint64_t, std::shared_ptr<Pending>> m_loading;
  mutable std::unordered_map<std::uint64_t, Ready> m_ready;
  mutable std::list<std::uint64_t> m_lru;  // front: most recent
  mutable std::unordered_map<std::string, std::shared_ptr<const ShardIndex>> m_shardIndices;
  mutable ChunkCacheStats m_stats;
};

}  // namespace unfurl::volume::zarr
