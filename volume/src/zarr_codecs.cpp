// Zarr chunk codecs, decoding side: blosc (c-blosc, every cname it was built with, the shuffle is
// in the frame header), zstd, zlib / gzip (zlib), crc32c (own table), bytes (endian) and transpose
// (element order, resolved into strides: the bytes are never permuted here).
// Spec sections: v2 "Chunks" / "Compressors"; v3 "Codecs" (bytes, transpose, blosc, zstd, gzip,
// crc32c).

#include <blosc.h>
#include <zlib.h>
#include <zstd.h>
#include <zstd_errors.h>

#include <array>
#include <cstring>
#include <limits>

#include "unfurl/core/error.hpp"
#include "zarr_format.hpp"

namespace unfurl::volume::zarr {
namespace {

std::array<std::uint32_t, 256> makeCrc32cTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;  // reflected Castagnoli
    table[i] = c;
  }
  return table;
}

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw InvalidInputError(where + ": " + what);
}

}  // namespace

std::uint32_t crc32c(const std::uint8_t* data, std::size_t size, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = makeCrc32cTable();
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

Bytes bloscDecode(const Bytes& in, std::size_t expected, const std::string& where) {
  std::size_t nbytes = 0;
  // blosc_cbuffer_validate checks the header against the buffer's size before anything is decoded.
  if (in.size() < BLOSC_MIN_HEADER_LENGTH || blosc_cbuffer_validate(in.data(), in.size(), &nbytes) != 0) {
    fail(where, "corrupt blosc frame (" + std::to_string(in.size()) + " bytes; header invalid)");
  }
  if (nbytes != expected) {
    fail(where,
         "blosc frame decodes to " + std::to_string(nbytes) + " bytes, the chunk holds " + std::to_string(expected));
  }
  Bytes out(expected);
  const int n = blosc_decompress_ctx(in.data(), out.data(), out.size(), 1);
  if (n < 0 || std::size_t(n) != expected) fail(where, "corrupt blosc frame (decompression failed)");
  return out;
}

Bytes zstdDecode(const Bytes& in, std::size_t expected, const std::string& where) {
  const unsigned long long declared = ZSTD_getFrameContentSize(in.data(), in.size());
  if (declared == ZSTD_CONTENTSIZE_ERROR) fail(where, "corrupt zstd frame");
  if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != expected) {
    fail(where,
         "zstd frame decodes to " + std::to_string(declared) + " bytes, the chunk holds " + std::to_string(expected));
  }
  Bytes out(expected);
  const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
  if (ZSTD_isError(n)) {
    if (ZSTD_getErrorCode(n) == ZSTD_error_dstSize_tooSmall) {
      fail(where, "zstd data decodes to more than the chunk's " + std::to_string(expected) + " bytes");
    }
    fail(where, std::string("corrupt zstd data (") + ZSTD_getErrorName(n) + ")");
  }
  if (n != expected) {
    fail(where, "zstd data decodes to " + std::to_string(n) + " bytes, the chunk holds " + std::to_string(expected));
  }
  return out;
}

Bytes inflateDecode(const Bytes& in, std::size_t expected, bool gzip, const std::string& where) {
  const char* name = gzip ? "gzip" : "zlib";
  if (in.size() > std::numeric_limits<uInt>::max() || expected >= std::numeric_limits<uInt>::max()) {
    fail(where, std::string(name) + " chunk too large");
  }
  z_stream zs{};
  if (inflateInit2(&zs, gzip ? 16 + MAX_WBITS : MAX_WBITS) != Z_OK) throw InternalError("inflateInit2 failed");
  Bytes out(expected + 1);  // one spare byte: more output than declared is detected, not allocated
  zs.next_in = const_cast<Bytef*>(in.data());
  zs.avail_in = uInt(in.size());
  zs.next_out = out.data();
  zs.avail_out = uInt(out.size());
  const int rc = inflate(&zs, Z_FINISH);
  const std::size_t produced = zs.total_out;
  inflateEnd(&zs);
  if (produced > expected) {
    fail(where, std::string(name) + " data decodes to more than the chunk's " + std::to_string(expected) + " bytes");
  }
  if (rc != Z_STREAM_END) {
    fail(where,
         std::string("corrupt or truncated ") + name + " data" + (zs.msg ? std::string(" (") + zs.msg + ")" : ""));
  }
  if (produced != expected) {
    fail(where, std::string(name) + " data decodes to " + std::to_string(produced) + " bytes, the chunk holds " +
                    std::to_string(expected));
  }
  out.resize(expected);
  return out;
}

DecodedChunk decodeChunk(const std::vector<Codec>& chain, Bytes stored, const std::vector<std::uint64_t>& chunkShape,
                         const DataType& dtype, const std::string& where) {
  const std::size_t n = chunkShape.size();
  std::uint64_t elements = 1;
  for (std::uint64_t s : chunkShape) elements *= s;  // checked by the caller (the array's chunk shape)
  const std::uint64_t elementBytes = elements * std::uint64_t(dtype.size);

  // v3 "Codecs": array -> array (transpose) first, then one array -> bytes (bytes), then
  // bytes -> bytes (compressors, crc32c). Find the array -> bytes codec.
  std::size_t bytesAt = chain.size();
  for (std::size_t i = 0; i < chain.size(); ++i) {
    if (chain[i].kind == Codec::Kind::Bytes) {
      bytesAt = i;
      break;
    }
    if (chain[i].kind != Codec::Kind::Transpose) fail(where, "codec chain has a bytes-to-bytes codec before 'bytes'");
  }
  if (bytesAt == chain.size()) fail(where, "codec chain has no 'bytes' codec");

  // Decode bytes -> bytes codecs, last first. A compressor's output size is the element bytes
  // plus the crc32c trailers between it and the bytes codec.
  for (std::size_t i = chain.size(); i-- > bytesAt + 1;) {
    const Codec& c = chain[i];
    std::uint64_t expected = elementBytes;
    if (c.kind != Codec::Kind::Crc32c) {
      for (std::size_t j = bytesAt + 1; j < i; ++j) {
        if (chain[j].kind != Codec::Kind::Crc32c) fail(where, "codec chain with two compressors is not supported");
        expected += 4;
      }
    }
    switch (c.kind) {
      case Codec::Kind::Crc32c: {
        // v3 "crc32c": the encoded value is the input followed by its CRC-32C, little-endian.
        if (stored.size() < 4) fail(where, "chunk shorter than its crc32c checksum");
        const std::size_t body = stored.size() - 4;
        const std::uint32_t want = std::uint32_t(stored[body]) | std::uint32_t(stored[body + 1]) << 8 |
                                   std::uint32_t(stored[body + 2]) << 16 | std::uint32_t(stored[body + 3]) << 24;
        const std::uint32_t got = crc32c(stored.data(), body);
        if (got != want)
          fail(where, "crc32c mismatch (stored " + std::to_string(want) + ", computed " + std::to_string(got) + ")");
        stored.resize(body);
        break;
      }
      case Codec::Kind::Blosc: stored = bloscDecode(stored, expected, where); break;
      case Codec::Kind::Zstd: stored = zstdDecode(stored, expected, where); break;
      case Codec::Kind::Gzip: stored = inflateDecode(stored, expected, true, where); break;
      case Codec::Kind::Zlib: stored = inflateDecode(stored, expected, false, where); break;
      default: fail(where, "codec chain has an array codec after 'bytes'");
    }
  }
  if (stored.size() != elementBytes) {
    fail(where, "chunk holds " + std::to_string(stored.size()) + " bytes, expected " + std::to_string(elementBytes) +
                    " (" + std::to_string(elements) + " elements of " + std::to_string(dtype.size) + " bytes)");
  }

  // Shape after the transposes, in order; C-order strides there; then map strides back.
  std::vector<std::vector<std::uint64_t>> shapes{chunkShape};
  for (std::size_t i = 0; i < bytesAt; ++i) {
    const auto& order = chain[i].order;
    if (order.size() != n)
      fail(where,
           "transpose order has " + std::to_string(order.size()) + " entries for " + std::to_string(n) + " dimensions");
    std::vector<std::uint64_t> next(n);
    for (std::size_t k = 0; k < n; ++k) next[k] = shapes.back()[std::size_t(order[k])];
    shapes.push_back(next);
  }
  std::vector<std::uint64_t> strides(n);
  std::uint64_t s = 1;
  for (std::size_t k = n; k-- > 0;) {
    strides[k] = s;
    s *= shapes.back()[k];
  }
  // v3 "transpose": encoded[k] = decoded[order[k]], so decoded axis order[k] has encoded stride k.
  for (std::size_t i = bytesAt; i-- > 0;) {
    std::vector<std::uint64_t> prev(n);
    for (std::size_t k = 0; k < n; ++k) prev[std::size_t(chain[i].order[k])] = strides[k];
    strides = prev;
  }
  DecodedChunk out;
  out.data = std::move(stored);
  out.strides = std::move(strides);
  out.bigEndian = dtype.size > 1 && chain[bytesAt].bigEndian;
  return out;
}

}  // namespace unfurl::volume::zarr
