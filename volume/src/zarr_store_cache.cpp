// Persistent on-disk cache in front of a (remote) Zarr store. Layout:
//   cacheDir/<origin id>/origin.txt            the origin's describe("") (credentials removed)
//   cacheDir/<origin id>/<hh>/<hash>-<what>    one value, range or missing-key marker
// where <origin id> and <hash> are FNV-1a 64 hashes (hex) of the origin's location and of the
// key, and <what> is "w" (whole value), "r<offset>-<length>", "s<length>" or "missing". Names are
// hex digits only: no key can make the cache write outside cacheDir.
// File format (little endian): "UNFZCAC1", u32 flags (1 = missing key), u32 key length,
// u64 payload length, u64 FNV-1a 64 of key + payload, the key, the payload. A file whose size,
// magic, key or checksum does not match is ignored (counted in cacheRejected), refetched and
// replaced. Files are written to a temporary name and renamed.

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <thread>

#include "unfurl/core/error.hpp"
#include "zarr_store.hpp"

namespace unfurl::volume::zarr {

namespace {

namespace fs = std::filesystem;

constexpr char kMagic[8] = {'U', 'N', 'F', 'Z', 'C', 'A', 'C', '1'};
constexpr std::size_t kHeader = 8 + 4 + 4 + 8 + 8;

std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h = 1469598103934665603ull) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

std::string hex64(std::uint64_t v) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(v));
  return text;
}

template <class T>
void putLe(std::vector<std::uint8_t>& out, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(std::uint8_t(std::uint64_t(v) >> (8 * i)));
}
template <class T>
T readLe(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) v |= std::uint64_t(p[i]) << (8 * i);
  return T(v);
}

class CachedStore final : public Store {
public:
  CachedStore(std::unique_ptr<Store> origin, const fs::path& cacheDir) : m_origin(std::move(origin)) {
    const std::string where = m_origin->describe("");
    m_dir = cacheDir / hex64(fnv1a(where.data(), where.size()));
    std::error_code ec;
    fs::create_directories(m_dir, ec);
    if (ec) throw IoError(fileMessage(m_dir, "cannot create the cache folder: " + ec.message()));
    const fs::path note = m_dir / "origin.txt";
    if (!fs::exists(note, ec)) {
      const std::string text = where + "\n";
      writeAtomically(note, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    }
  }

  std::string describe(const std::string& key) const override { return m_origin->describe(key); }

  StoreStats stats() const override {
    StoreStats s;
    s.requests = m_requests.load();
    s.bytesFetched = m_bytes.load();
    s.cacheHits = m_hits.load();
    s.cacheRejected = m_rejected.load();
    s.retries = m_origin->stats().retries;
    return s;
  }

  std::vector<std::optional<Bytes>> read(std::span<const Request> requests) override {
    std::vector<std::optional<Bytes>> results(requests.size());
    std::vector<Request> misses;
    std::vector<std::size_t> missIndex;
    for (std::size_t i = 0; i < requests.size(); ++i) {
      const Request& r = requests[i];
      bool missing = false;
      if (auto cached = load(r.key, "missing", missing)) {  // a remembered missing key
        if (missing) {
          ++m_hits;
          continue;
        }
      }
      if (auto cached = load(r.key, what(r), missing); cached && !missing) {
        ++m_hits;
        m_bytes += cached->size();
        results[i] = std::move(cached);
        continue;
      }
      misses.push_back(r);
      missIndex.push_back(i);
    }
    if (!misses.empty()) {
      auto fetched = m_origin->read(misses);
      for (std::size_t m = 0; m < misses.size(); ++m) {
        const Request& r = misses[m];
        if (fetched[m]) {
          save(r.key, what(r), false, *fetched[m]);
          m_bytes += fetched[m]->size();
        } else {
          save(r.key, "missing", true, Bytes());
        }
        results[missIndex[m]] = std::move(fetched[m]);
      }
    }
    m_requests += requests.size();
    return results;
  }

private:
  static std::string what(const Request& r) {
    char text[48];
    if (r.kind == Request::Kind::Range)
      std::snprintf(text, sizeof text, "r%llu-%llu", (unsigned long long)r.offset, (unsigned long long)r.length);
    else if (r.kind == Request::Kind::Suffix)
      std::snprintf(text, sizeof text, "s%llu", (unsigned long long)r.length);
    else
      std::snprintf(text, sizeof text, "w");
    return text;
  }

  fs::path pathFor(const std::string& key, const std::string& what) const {
    const std::string h = hex64(fnv1a(key.data(), key.size()));
    return m_dir / h.substr(0, 2) / (h + "-" + what);
  }

  // The payload of a valid cache file (missing = its marker flag), or nullopt (absent or invalid).
  std::optional<Bytes> load(const std::string& key, const std::string& what, bool& missing) {
    missing = false;
    const fs::path path = pathFor(key, what);
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    if (!f) return std::nullopt;
    const std::streamoff size = f.tellg();
    f.seekg(0);
    Bytes data(std::size_t(std::max<std::streamoff>(size, 0)));
    if (size < 0 || !f.read(reinterpret_cast<char*>(data.data()), size)) return reject(path);
    if (data.size() < kHeader || std::memcmp(data.data(), kMagic, 8) != 0) return reject(path);
    const auto flags = readLe<std::uint32_t>(&data[8]);
    const auto keyLength = readLe<std::uint32_t>(&data[12]);
    const auto payload = readLe<std::uint64_t>(&data[16]);
    const auto checksum = readLe<std::uint64_t>(&data[24]);
    if (keyLength != key.size() || data.size() - kHeader != keyLength + payload) return reject(path);
    if (std::memcmp(&data[kHeader], key.data(), key.size()) != 0) return std::nullopt;  // hash collision
    if (fnv1a(data.data() + kHeader, data.size() - kHeader) != checksum) return reject(path);
    missing = (flags & 1u) != 0;
    return Bytes(data.begin() + std::ptrdiff_t(kHeader + keyLength), data.end());
  }

  std::optional<Bytes> reject(const fs::path& path) {
    ++m_rejected;
    std::error_code ec;
    fs::remove(path, ec);
    return std::nullopt;
  }

  void save(const std::string& key, const std::string& what, bool missing, const Bytes& payload) {
    Bytes file;
    file.reserve(kHeader + key.size() + payload.size());
    file.insert(file.end(), kMagic, kMagic + 8);
    putLe<std::uint32_t>(file, missing ? 1u : 0u);
    putLe<std::uint32_t>(file, std::uint32_t(key.size()));
    putLe<std::uint64_t>(file, payload.size());
    putLe<std::uint64_t>(file, 0);  // checksum, below
    file.insert(file.end(), key.begin(), key.end());
    file.insert(file.end(), payload.begin(), payload.end());
    const std::uint64_t sum = fnv1a(file.data() + kHeader, file.size() - kHeader);
    for (int i = 0; i < 8; ++i) file[24 + i] = std::uint8_t(sum >> (8 * i));
    const fs::path path = pathFor(key, what);
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
    writeAtomically(path, file.data(), file.size());
  }

  static void writeAtomically(const fs::path& path, const std::uint8_t* data, std::size_t size) {
    thread_local std::mt19937_64 rng(std::random_device{}());
    fs::path tmp = path;
    tmp += ".tmp-" + std::to_string(getpid()) + "-" + hex64(rng());
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      if (!f) throw IoError(fileMessage(tmp, "cannot create the cache file"));
      f.write(reinterpret_cast<const char*>(data), std::streamsize(size));
      f.flush();
      if (!f) {
        f.close();
        std::error_code ec;
        fs::remove(tmp, ec);
        throw IoError(fileMessage(tmp, "cannot write the cache file (disk full?)"));
      }
    }
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) {
      fs::remove(tmp, ec);
      throw IoError(fileMessage(path, "cannot rename the cache file into place: " + ec.message()));
    }
  }

  std::unique_ptr<Store> m_origin;
  fs::path m_dir;
  std::atomic<std::uint64_t> m_requests{0}, m_bytes{0}, m_hits{0}, m_rejected{0};
};

}  // namespace

std::unique_ptr<Store> openCachedStore(std::unique_ptr<Store> origin, const std::filesystem::path& cacheDir) {
  if (!origin) throw InternalError("openCachedStore: no origin store");
  return std::make_unique<CachedStore>(std::move(origin), cacheDir);
}

}  // namespace unfurl::volume::zarr
