// A Zarr store in a local folder: a key is a relative path below the root, checked before use so
// that a store's metadata can never name a file outside it (a symlink the user made is followed).

#include <cstdio>
#include <fstream>
#include <mutex>
#include <system_error>

#include "unfurl/core/error.hpp"
#include "zarr_store.hpp"

namespace unfurl::volume::zarr {

void checkKey(const std::string& key) {
  auto refuse = [&](const char* why) {
    throw InvalidInputError("zarr key '" + key + "' refused: " + why + " (keys must stay inside the store)");
  };
  if (key.empty()) refuse("empty key");
  if (key.front() == '/') refuse("absolute path");
  if (key.find('\\') != std::string::npos) refuse("backslash");
  if (key.find('\0') != std::string::npos) refuse("NUL byte");
  if (key.size() >= 2 && key[1] == ':') refuse("drive letter");
  std::size_t start = 0;
  while (start <= key.size()) {
    std::size_t end = key.find('/', start);
    if (end == std::string::npos) end = key.size();
    const std::string_view seg(key.data() + start, end - start);
    if (seg.empty()) refuse("empty path segment");
    if (seg == "." || seg == "..") refuse("'.' or '..' segment");
    start = end + 1;
  }
}

namespace {

class LocalStore final : public Store {
public:
  explicit LocalStore(std::filesystem::path root) : m_root(std::move(root)) {}

  std::vector<std::optional<Bytes>> read(std::span<const Request> requests) override {
    std::vector<std::optional<Bytes>> out;
    out.reserve(requests.size());
    for (const Request& r : requests) out.push_back(readOne(r));
    return out;
  }

  std::string describe(const std::string& key) const override { return (m_root / key).string(); }

  StoreStats stats() const override {
    std::lock_guard lock(m_mutex);
    return m_stats;
  }

private:
  std::optional<Bytes> readOne(const Request& r) {
    checkKey(r.key);
    const std::filesystem::path path = m_root / r.key;
    std::ifstream in(path, std::ios::binary);
    {
      std::lock_guard lock(m_mutex);
      ++m_stats.requests;
    }
    if (!in) {
      std::error_code ec;
      if (!std::filesystem::exists(path, ec)) return std::nullopt;
      throw IoError(path.string() + ": cannot be read");
    }
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    if (size < 0) throw IoError(path.string() + ": cannot be read (not a regular file?)");
    std::uint64_t offset = 0, length = std::uint64_t(size);
    if (r.kind == Request::Kind::Range) {
      if (r.offset > std::uint64_t(size) || r.length > std::uint64_t(size) - r.offset) {
        throw InvalidInputError(path.string() + ": range [" + std::to_string(r.offset) + ", " +
                                std::to_string(r.offset) + "+" + std::to_string(r.length) + ") reaches past the end (" +
                                std::to_string(size) + " bytes)");
      }
      offset = r.offset;
      length = r.length;
    } else if (r.kind == Request::Kind::Suffix) {
      if (r.length > std::uint64_t(size)) {
        throw InvalidInputError(path.string() + ": the last " + std::to_string(r.length) +
                                " bytes were requested of a " + std::to_string(size) + "-byte file");
      }
      offset = std::uint64_t(size) - r.length;
      length = r.length;
    }
    Bytes data(length);
    in.seekg(std::streamoff(offset));
    if (length > 0 && !in.read(reinterpret_cast<char*>(data.data()), std::streamsize(length))) {
      throw IoError(path.string() + ": read failed");
    }
    std::lock_guard lock(m_mutex);
    m_stats.bytesFetched += length;
    return data;
  }

  std::filesystem::path m_root;
  mutable std::mutex m_mutex;
  StoreStats m_stats;
};

}  // namespace

std::unique_ptr<Store> openLocalStore(const std::filesystem::path& root) {
  std::error_code ec;
  if (!std::filesystem::is_directory(root, ec)) throw IoError(root.string() + ": not a readable folder");
  return std::make_unique<LocalStore>(root);
}

}  // namespace unfurl::volume::zarr
