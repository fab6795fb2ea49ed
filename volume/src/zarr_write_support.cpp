// Shared by the OME-Zarr volume and image writers: dtype conversion, chunk encoding, atomic
// files and the final rename of the store folder.

#include "zarr_write_support.hpp"

#include <blosc.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>

#include "unfurl/core/error.hpp"

namespace unfurl::volume::detail {

namespace fs = std::filesystem;
using Json = nlohmann::json;

int elementSize(ZarrDtype d) { return d == ZarrDtype::UInt8 ? 1 : d == ZarrDtype::UInt16 ? 2 : 4; }

const char* numpyDtype(ZarrDtype d) { return d == ZarrDtype::UInt8 ? "|u1" : d == ZarrDtype::UInt16 ? "<u2" : "<f4"; }

// The value as stored (rounded to nearest and clamped for integers, NaN → 0), as a float.
float quantize(float v, ZarrDtype d) {
  if (!(v == v)) return 0.0f;
  if (d == ZarrDtype::Float32) return v;
  const float hi = d == ZarrDtype::UInt8 ? 255.0f : 65535.0f;
  return std::clamp(std::floor(v + 0.5f), 0.0f, hi);
}

void storeValue(std::uint8_t* out, float q, ZarrDtype d) {
  if (d == ZarrDtype::UInt8) {
    *out = std::uint8_t(q);
  } else if (d == ZarrDtype::UInt16) {
    const std::uint16_t v = std::uint16_t(q);
    out[0] = std::uint8_t(v & 0xff), out[1] = std::uint8_t(v >> 8);  // little endian ("<u2")
  } else {
    std::uint32_t bits;
    std::memcpy(&bits, &q, 4);
    for (int i = 0; i < 4; ++i) out[i] = std::uint8_t(bits >> (8 * i));
  }
}

// Writes `size` bytes to path via a temporary name in the same folder and a rename.
void writeAtomically(const fs::path& path, const void* data, std::size_t size) {
  fs::path tmp = path;
  tmp += ".tmp-" + std::to_string(getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw IoError(fileMessage(tmp, "cannot create the file"));
    f.write(static_cast<const char*>(data), std::streamsize(size));
    f.flush();
    if (!f) {
      f.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw IoError(fileMessage(tmp, "write failed (disk full?)"));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(fileMessage(path, "cannot rename the temporary file into place"));
  }
}

void writeJson(const fs::path& path, const Json& j) {
  const std::string text = j.dump(2) + "\n";
  writeAtomically(path, text.data(), text.size());
}

std::string randomSuffix() {
  std::random_device rd;
  static const char kDigits[] = "0123456789abcdef";
  std::string s;
  for (int i = 0; i < 8; ++i) s += kDigits[rd() % 16];
  return s;
}

nlohmann::json zarrayJson(const nlohmann::json& shape, const nlohmann::json& chunks, ZarrDtype dtype,
                          const ZarrCompression& compression) {
  return {{"zarr_format", 2},
          {"shape", shape},
          {"chunks", chunks},
          {"dtype", numpyDtype(dtype)},
          {"compressor", compressorJson(compression)},
          {"fill_value", 0},
          {"order", "C"},
          {"filters", nullptr},
          {"dimension_separator", "/"}};
}

nlohmann::json compressorJson(const ZarrCompression& c) {
  if (c.codec == "none") return nullptr;
  return {{"id", "blosc"},
          {"cname", c.codec},
          {"clevel", c.level},
          {"shuffle", c.shuffle == "none"   ? 0
                      : c.shuffle == "byte" ? 1
                                            : 2},
          {"blocksize", 0}};
}

std::size_t writeChunk(const fs::path& path, const ZarrCompression& c, std::size_t typeSize,
                       const std::vector<std::uint8_t>& chunk) {
  if (c.codec == "none") {
    writeAtomically(path, chunk.data(), chunk.size());
    return chunk.size();
  }
  const int shuffle = c.shuffle == "none" ? BLOSC_NOSHUFFLE : c.shuffle == "byte" ? BLOSC_SHUFFLE : BLOSC_BITSHUFFLE;
  std::vector<std::uint8_t> packed(chunk.size() + BLOSC_MAX_OVERHEAD);
  const int n = blosc_compress_ctx(c.level, shuffle, typeSize, chunk.size(), chunk.data(), packed.data(), packed.size(),
                                   c.codec.c_str(), 0, 1);
  if (n <= 0) throw InternalError(fileMessage(path, "Blosc compression failed (" + std::to_string(n) + ")"));
  writeAtomically(path, packed.data(), std::size_t(n));
  return std::size_t(n);
}

void publishFolder(const fs::path& partial, const fs::path& output, bool overwrite) {
  std::error_code ec;
  fs::path old;
  if (fs::exists(output, ec)) {
    if (!overwrite) throw IoError(fileMessage(output, "appeared while writing; not replaced"));
    old = output;
    old += ".old-" + randomSuffix();
    fs::rename(output, old, ec);
    if (ec) throw IoError(fileMessage(output, "cannot move the existing store aside: " + ec.message()));
  }
  fs::rename(partial, output, ec);
  if (ec) {
    if (!old.empty()) fs::rename(old, output, ec);
    throw IoError(fileMessage(output, "cannot rename " + partial.string() + " into place"));
  }
  if (!old.empty()) fs::remove_all(old, ec);
}

}  // namespace unfurl::volume::detail
