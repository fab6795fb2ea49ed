#pragma once
// Internal: where a Zarr store's keys live. A store maps keys ("0/.zarray", "0/12.3.4",
// "zarr.json", "c/0/1/2") to bytes; the Zarr layer above it knows nothing of files or URLs.
// Back-ends: a local folder (zarr_store_local.cpp), HTTP(S) through libcurl (zarr_store_http.cpp),
// and a persistent on-disk cache in front of a remote store (zarr_store_cache.cpp).
//
// Thread safety: every member may be called from several threads at once.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace unfurl::volume::zarr {

using Bytes = std::vector<std::uint8_t>;

/// One read: the whole value, the bytes [offset, offset + length), or the last `length` bytes
/// (a shard index stored at the end).
struct Request {
  enum class Kind { Whole, Range, Suffix };
  std::string key;
  Kind kind = Kind::Whole;
  std::uint64_t offset = 0;  ///< Range only
  std::uint64_t length = 0;  ///< Range and Suffix
};

/// What a store did, for reports and benchmarks (monotonic counters).
struct StoreStats {
  std::uint64_t requests = 0;       ///< reads answered (found or not)
  std::uint64_t bytesFetched = 0;   ///< payload bytes delivered
  std::uint64_t retries = 0;        ///< transfers repeated after a transient failure
  std::uint64_t cacheHits = 0;      ///< answered from a persistent cache without the origin
};

class Store {
public:
  virtual ~Store() = default;

  /// Reads every request, up to the store's transfer limit at once (a local store reads them in
  /// order). result[i] is nullopt when requests[i].key does not exist (no file, HTTP 404/403 on
  /// a missing object). A range reaching past the end of the value, a transfer that keeps failing
  /// after its retries, or an unreadable file throws (InvalidInputError / IoError) with a message
  /// naming describe(key).
  virtual std::vector<std::optional<Bytes>> read(std::span<const Request> requests) = 0;

  /// One whole value (read of one Request).
  std::optional<Bytes> get(const std::string& key) {
    const Request r{key};
    return std::move(read(std::span<const Request>(&r, 1)).front());
  }

  /// For messages: the store's location with the key appended ("/data/s.zarr/0/1.2.3",
  /// "https://host/s.zarr/0/1.2.3"), credentials removed.
  virtual std::string describe(const std::string& key) const = 0;

  virtual StoreStats stats() const = 0;
};

/// A local folder. Keys are checked before use: an empty segment, "." or "..", a backslash or an
/// absolute key is refused (InvalidInputError), so metadata can never reach outside the root.
/// \throw IoError if root is not a readable folder.
std::unique_ptr<Store> openLocalStore(const std::filesystem::path& root);

/// Throws InvalidInputError naming the key when it could leave a store's root ("..", "/x", "a//b").
void checkKey(const std::string& key);

}  // namespace unfurl::volume::zarr
