#pragma once
// Internal: a Zarr array's metadata (v2 ".zarray", v3 "zarr.json") parsed into plain structs, and
// the chunk codecs that turn a stored chunk into its element bytes. No OpenVDB, no JSON library in
// this header. Specs: Zarr storage specification 2 (https://zarr-specs.readthedocs.io/en/latest/v2/v2.0.html)
// and Zarr core specification 3.0 with the sharding_indexed codec.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "zarr_store.hpp"

namespace unfurl::volume::zarr {

/// v2 "Data type encoding" / v3 "data_type": one fixed-size numeric element.
struct DataType {
  char kind = 'u';           ///< 'u' unsigned, 'i' signed, 'f' IEEE float, 'b' bool
  int size = 1;              ///< bytes: 1, 2, 4, 8
  bool bigEndian = false;    ///< the stored byte order (v2: the '>' prefix; v3: the bytes codec)
  std::string name() const;  ///< "uint8", "int16", "float32", ...
};

/// One codec of a chunk's chain (v2: the compressor; v3: "codecs").
struct Codec {
  enum class Kind { Bytes, Transpose, Blosc, Zstd, Gzip, Zlib, Crc32c, Sharding };
  Kind kind = Kind::Bytes;
  bool bigEndian = false;  ///< Bytes: "endian": "big"
  std::vector<int> order;  ///< Transpose: the permutation
  // Sharding ("sharding_indexed"): inner chunk shape, its chain, the index's chain and place.
  std::vector<std::uint64_t> innerChunk;
  std::vector<Codec> inner;
  std::vector<Codec> index;
  bool indexAtEnd = true;
};

struct ArrayMeta {
  int zarrFormat = 2;
  std::vector<std::uint64_t> shape;
  std::vector<std::uint64_t> chunks;  ///< the chunk grid (for a sharded v3 array: the shard shape)
  DataType dtype;
  double fill = 0.0;                        ///< fill_value (NaN / ±inf allowed); null reads as 0
  bool fortranOrder = false;                ///< v2 "order": "F"
  char separator = '.';                     ///< v2 dimension_separator / v3 chunk_key_encoding separator
  bool defaultKeys = false;                 ///< v3 "default" chunk key encoding: "c" + sep + coords
  std::vector<Codec> codecs;                ///< in encoding order (v2: at most one compressor)
  std::vector<std::string> dimensionNames;  ///< v3 dimension_names (empty strings when null)
};

/// Parses a v2 ".zarray" document. `where` names it in messages (store + key).
/// \throw InvalidInputError naming `where`, the field and the problem.
ArrayMeta parseZarrayV2(const std::string& text, const std::string& where);
/// Parses a v3 "zarr.json" whose node_type is "array".
ArrayMeta parseZarrJsonV3(const std::string& text, const std::string& where);

/// Overflow-checked product of a shape (throws InvalidInputError naming `where` on overflow or
/// if the product exceeds `limit`).
std::uint64_t checkedProduct(const std::vector<std::uint64_t>& v, const std::string& where,
                             std::uint64_t limit = ~std::uint64_t(0));

/// The store key of chunk `coords` of the array at prefix `arrayPath` ("" or "0/").
std::string chunkKey(const ArrayMeta& meta, const std::string& arrayPath, const std::vector<std::uint64_t>& coords);

// ---- codecs (zarr_codecs.cpp) ----

/// CRC-32C (Castagnoli), as the v3 crc32c codec and the shard index use it.
std::uint32_t crc32c(const std::uint8_t* data, std::size_t size, std::uint32_t crc = 0);

/// Decompressors: each refuses (InvalidInputError naming `where`) a frame that would decode to
/// more or fewer than `expected` bytes, checked before the output is allocated where the format
/// says its size (blosc, zstd) and by a bounded output otherwise (zlib, gzip).
Bytes bloscDecode(const Bytes& in, std::size_t expected, const std::string& where);
Bytes zstdDecode(const Bytes& in, std::size_t expected, const std::string& where);
/// gzip = true: a gzip member (RFC 1952); false: a zlib stream (RFC 1950).
Bytes inflateDecode(const Bytes& in, std::size_t expected, bool gzip, const std::string& where);

/// Where each element of a decoded chunk is: element (c0, c1, ...) of the chunk lies at byte
/// offset Σ cᵢ·strides[i]·itemsize of `data`, in byte order `bigEndian`.
struct DecodedChunk {
  Bytes data;
  std::vector<std::uint64_t> strides;  ///< in elements, per array axis
  bool bigEndian = false;
};

/// Runs a non-sharding chain backwards on a stored chunk of `chunkShape` elements.
/// \throw InvalidInputError naming `where` (a size mismatch, a crc mismatch, a corrupt frame).
DecodedChunk decodeChunk(const std::vector<Codec>& chain, Bytes stored, const std::vector<std::uint64_t>& chunkShape,
                         const DataType& dtype, const std::string& where);

}  // namespace unfurl::volume::zarr
