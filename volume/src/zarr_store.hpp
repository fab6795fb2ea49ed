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
  std::uint64_t cacheRejected = 0;  ///< persistent cache files found torn or corrupt (refetched)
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

/// Transfer settings of an HTTP(S) store. Every limit is a field; the defaults suit object storage.
struct HttpOptions {
  int transfersInFlight = 16;     ///< concurrent transfers of one read() (≥ 1)
  long connectTimeoutMs = 10000;  ///< TCP + TLS connect
  /// A transfer slower than lowSpeedBytesPerSecond for lowSpeedTimeSeconds (≥ 1) is aborted and
  /// retried: this catches stalled connections and a slow first byte.
  long lowSpeedBytesPerSecond = 1;
  long lowSpeedTimeSeconds = 30;
  long transferTimeoutMs = 0;  ///< whole transfer (0: none)
  /// Attempts after the first, on timeouts, connection failures and resets, truncated bodies
  /// (Content-Length not met), a 206 of the wrong length, HTTP 5xx, 408 and 429.
  int retries = 4;
  double backoffInitialSeconds = 0.1;  ///< wait before retry n: initial × 2^(n−1), capped
  double backoffMaxSeconds = 5.0;
  /// Skip TLS certificate and host name verification. Never the default; for test servers only.
  bool insecure = false;
  std::string caFile;  ///< PEM bundle to verify against (empty: the system's)
  std::string userAgent = "unfurl";
};

/// An HTTP(S) store rooted at baseUrl ("https://host/path/scan.zarr"; "s3://bucket/key" means
/// https://bucket.s3.amazonaws.com/key). Keys are appended after a "/" (a query in baseUrl, such
/// as a presigned signature, stays at the end). Credentials in the URL (user:pass@) are used
/// for the requests and never appear in describe() or in any message.
/// A 404, or a 403 (what S3 answers for a missing key without list permission), is a missing
/// key. 	hrow InvalidInputError for a URL that is not http(s):// or s3://.
std::unique_ptr<Store> openHttpStore(const std::string& baseUrl, const HttpOptions& options = {});

/// "s3://bucket/key" → "https://bucket.s3.amazonaws.com/key"; http(s) URLs unchanged.
/// 	hrow InvalidInputError for other schemes or an s3 URL without a bucket.
std::string httpUrlFor(const std::string& url);

/// The URL as messages may show it: user:password@ removed, a query string replaced by "?…".
std::string redactUrl(const std::string& url);

/// A persistent on-disk cache in front of `origin` (typically an HTTP store). Values, ranges and
/// missing keys fetched from the origin are kept under cacheDir/<origin identity>/ (file names
/// are hashes: keys never become paths); each file is written to a temporary name and renamed,
/// and carries a header with its length and checksum checked on every read (a torn or corrupt
/// file is refetched and replaced). stats().cacheHits counts answers the origin did not see;
/// stats().requests counts all reads (requests − cacheHits went to the origin).
/// 	hrow IoError if cacheDir cannot be created.
std::unique_ptr<Store> openCachedStore(std::unique_ptr<Store> origin, const std::filesystem::path& cacheDir);

}  // namespace unfurl::volume::zarr
