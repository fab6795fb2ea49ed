// Zarr array metadata: v2 ".zarray" (storage specification 2, "Metadata") and v3 "zarr.json"
// (core specification 3.0, "Array metadata"), parsed into ArrayMeta with every field checked.
// Every message names the document (store + key), the field and the problem.

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "unfurl/core/error.hpp"
#include "zarr_format.hpp"

namespace unfurl::volume::zarr {
namespace {

using nlohmann::json;

Codec codecOf(Codec::Kind kind) {
  Codec c;
  c.kind = kind;
  return c;
}

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw InvalidInputError(where + ": " + what);
}

json parseJson(const std::string& text, const std::string& where) {
  try {
    json j = json::parse(text);
    if (!j.is_object()) fail(where, "not a JSON object");
    return j;
  } catch (const json::exception& e) {  // parse errors, and number overflow (out_of_range 406)
    fail(where, std::string("invalid JSON (") + e.what() + ")");
  }
}

const json& field(const json& j, const char* name, const std::string& where) {
  const auto it = j.find(name);
  if (it == j.end()) fail(where, std::string("missing field '") + name + "'");
  return *it;
}

std::vector<std::uint64_t> uintList(const json& j, const char* name, const std::string& where, bool positive) {
  if (!j.is_array()) fail(where, std::string("'") + name + "' must be a list of integers");
  std::vector<std::uint64_t> out;
  for (const json& v : j) {
    if (!v.is_number_integer() || (v.is_number_integer() && !v.is_number_unsigned() && v.get<std::int64_t>() < 0)) {
      fail(where, std::string("'") + name + "' must hold non-negative integers, got " + v.dump());
    }
    const std::uint64_t x = v.get<std::uint64_t>();
    if (positive && x == 0) fail(where, std::string("'") + name + "' holds a zero chunk size");
    out.push_back(x);
  }
  return out;
}

std::string stringField(const json& j, const char* name, const std::string& where) {
  const json& v = field(j, name, where);
  if (!v.is_string()) fail(where, std::string("'") + name + "' must be a string, got " + v.dump());
  return v.get<std::string>();
}

// v2 "Data type encoding": byte order ('<', '>', '|'), kind, size.
DataType parseNumpyDtype(const json& j, const std::string& where) {
  if (!j.is_string()) fail(where, "'dtype' must be a string (structured dtypes are not supported), got " + j.dump());
  const std::string s = j.get<std::string>();
  DataType t;
  if (s.size() != 3 || std::strchr("<>|", s[0]) == nullptr || std::strchr("uifb", s[1]) == nullptr ||
      std::strchr("1248", s[2]) == nullptr) {
    fail(where, "unsupported dtype '" + s + "' (numeric little/big-endian u, i, f, b of 1, 2, 4 or 8 bytes)");
  }
  t.kind = s[1];
  t.size = s[2] - '0';
  t.bigEndian = s[0] == '>';
  if ((t.kind == 'f' && t.size < 4) || (t.kind == 'b' && t.size != 1)) fail(where, "unsupported dtype '" + s + "'");
  return t;
}

// v3 "Data types": the core numeric types.
DataType parseV3Dtype(const json& j, const std::string& where) {
  if (!j.is_string()) fail(where, "'data_type' must be a string, got " + j.dump());
  const std::string s = j.get<std::string>();
  static const std::pair<const char*, DataType> kTypes[] = {
      {"bool", {'b', 1}},  {"uint8", {'u', 1}},   {"int8", {'i', 1}},   {"uint16", {'u', 2}},
      {"int16", {'i', 2}}, {"uint32", {'u', 4}},  {"int32", {'i', 4}},  {"uint64", {'u', 8}},
      {"int64", {'i', 8}}, {"float32", {'f', 4}}, {"float64", {'f', 8}}};
  for (const auto& [name, type] : kTypes) {
    if (s == name) return type;
  }
  fail(where, "unsupported data_type '" + s + "'");
}

// v2 "fill_value" / v3 "fill_value": a number, null (v2: no fill; read as 0), "NaN",
// "Infinity", "-Infinity", or (v3, floats) the bits as a hex string "0x...".
double parseFill(const json& j, const DataType& t, const std::string& where) {
  if (j.is_null()) return 0.0;
  if (j.is_boolean()) return j.get<bool>() ? 1.0 : 0.0;
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "NaN") return std::numeric_limits<double>::quiet_NaN();
    if (s == "Infinity") return std::numeric_limits<double>::infinity();
    if (s == "-Infinity") return -std::numeric_limits<double>::infinity();
    if (t.kind == 'f' && s.size() == 2 + 2 * std::size_t(t.size) && s.rfind("0x", 0) == 0) {
      const std::uint64_t bits = std::stoull(s.substr(2), nullptr, 16);
      if (t.size == 4) {
        float f;
        const std::uint32_t b = std::uint32_t(bits);
        std::memcpy(&f, &b, 4);
        return f;
      }
      double d;
      std::memcpy(&d, &bits, 8);
      return d;
    }
  }
  fail(where, "unsupported fill_value " + j.dump());
}

void checkRank(const ArrayMeta& m, const std::string& where) {
  if (m.shape.empty()) fail(where, "0-dimensional arrays are not supported");
  if (m.chunks.size() != m.shape.size()) {
    fail(where, "chunk shape has " + std::to_string(m.chunks.size()) + " dimensions, shape has " +
                    std::to_string(m.shape.size()));
  }
  checkedProduct(m.shape, where + " (shape)");
  // A decoded chunk must be addressable in memory: at most 2^31 bytes (64³..512³ in practice).
  const std::uint64_t elements = checkedProduct(m.chunks, where + " (chunk shape)");
  if (elements > (std::uint64_t(1) << 31) / std::uint64_t(m.dtype.size)) {
    fail(where, "chunks of " + std::to_string(elements) + " elements exceed the 2 GiB chunk limit");
  }
}

// v3 blosc "shuffle" is "noshuffle" / "shuffle" / "bitshuffle"; the frame header carries it too.
Codec parseV3Codec(const json& c, const std::string& where, int depth);

std::vector<Codec> parseV3Chain(const json& j, const std::string& where, int depth) {
  if (!j.is_array() || j.empty()) fail(where, "'codecs' must be a non-empty list");
  std::vector<Codec> chain;
  for (const json& c : j) chain.push_back(parseV3Codec(c, where, depth));
  return chain;
}

Codec parseV3Codec(const json& c, const std::string& where, int depth) {
  std::string name;
  json config = json::object();
  if (c.is_string()) {
    name = c.get<std::string>();
  } else if (c.is_object()) {
    name = stringField(c, "name", where);
    if (c.contains("configuration")) config = c["configuration"];
    if (!config.is_object()) fail(where, "codec '" + name + "' configuration must be an object");
  } else {
    fail(where, "a codec must be an object, got " + c.dump());
  }
  Codec k;
  if (name == "bytes") {
    k.kind = Codec::Kind::Bytes;
    if (config.contains("endian")) {
      const std::string e = stringField(config, "endian", where);
      if (e != "little" && e != "big") fail(where, "bytes codec endian must be 'little' or 'big', got '" + e + "'");
      k.bigEndian = e == "big";
    }
  } else if (name == "transpose") {
    k.kind = Codec::Kind::Transpose;
    const json& order = field(config, "order", where);
    if (!order.is_array()) fail(where, "transpose order must be a list of axes");
    for (const json& a : order) {
      if (!a.is_number_integer()) fail(where, "transpose order must hold integers, got " + a.dump());
      k.order.push_back(a.get<int>());
    }
  } else if (name == "blosc") {
    k.kind = Codec::Kind::Blosc;
  } else if (name == "zstd") {
    k.kind = Codec::Kind::Zstd;
  } else if (name == "gzip") {
    k.kind = Codec::Kind::Gzip;
  } else if (name == "crc32c") {
    k.kind = Codec::Kind::Crc32c;
  } else if (name == "sharding_indexed") {
    // "Sharding codec": chunk_shape, codecs, index_codecs, index_location.
    if (depth > 0) fail(where, "nested sharding_indexed codecs are not supported");
    k.kind = Codec::Kind::Sharding;
    k.innerChunk = uintList(field(config, "chunk_shape", where), "chunk_shape", where, true);
    k.inner = parseV3Chain(field(config, "codecs", where), where, depth + 1);
    if (config.contains("index_codecs")) {
      k.index = parseV3Chain(config["index_codecs"], where, depth + 1);
    } else {
      k.index = {codecOf(Codec::Kind::Bytes), codecOf(Codec::Kind::Crc32c)};
    }
    if (config.contains("index_location")) {
      const std::string loc = stringField(config, "index_location", where);
      if (loc != "start" && loc != "end") fail(where, "index_location must be 'start' or 'end', got '" + loc + "'");
      k.indexAtEnd = loc == "end";
    }
    for (const Codec& ic : k.index) {
      if (ic.kind != Codec::Kind::Bytes && ic.kind != Codec::Kind::Crc32c) {
        fail(where, "shard index_codecs may hold only 'bytes' and 'crc32c'");
      }
    }
  } else {
    fail(where, "unsupported codec '" + name + "'");
  }
  return k;
}

}  // namespace

std::string DataType::name() const {
  if (kind == 'b') return "bool";
  if (kind == 'f') return size == 4 ? "float32" : "float64";
  return std::string(kind == 'u' ? "uint" : "int") + std::to_string(size * 8);
}

std::uint64_t checkedProduct(const std::vector<std::uint64_t>& v, const std::string& where, std::uint64_t limit) {
  std::uint64_t p = 1;
  for (std::uint64_t x : v) {
    if (x != 0 && p > limit / x) fail(where, "the product of the dimensions overflows");
    p *= x;
  }
  return p;
}

ArrayMeta parseZarrayV2(const std::string& text, const std::string& where) {
  const json j = parseJson(text, where);
  ArrayMeta m;
  const json& format = field(j, "zarr_format", where);
  if (!format.is_number_integer() || format.get<int>() != 2) fail(where, "zarr_format must be 2, got " + format.dump());
  m.zarrFormat = 2;
  m.shape = uintList(field(j, "shape", where), "shape", where, false);
  m.chunks = uintList(field(j, "chunks", where), "chunks", where, true);
  m.dtype = parseNumpyDtype(field(j, "dtype", where), where);
  m.fill = parseFill(field(j, "fill_value", where), m.dtype, where);
  const std::string order = stringField(j, "order", where);
  if (order != "C" && order != "F") fail(where, "order must be 'C' or 'F', got '" + order + "'");
  m.fortranOrder = order == "F";
  if (j.contains("dimension_separator")) {
    const std::string sep = stringField(j, "dimension_separator", where);
    if (sep != "." && sep != "/") fail(where, "dimension_separator must be '.' or '/', got '" + sep + "'");
    m.separator = sep[0];
  }
  const json& filters = field(j, "filters", where);
  if (!filters.is_null() && !(filters.is_array() && filters.empty())) {
    std::string id = filters.dump();
    if (filters.is_array() && filters[0].is_object() && filters[0].contains("id")) id = filters[0]["id"].dump();
    fail(where, "filters are not supported (found " + id + ")");
  }
  checkRank(m, where);
  // The chain: [transpose for F order] + bytes (the dtype's byte order) + the compressor.
  if (m.fortranOrder) {
    Codec t = codecOf(Codec::Kind::Transpose);
    for (std::size_t i = m.shape.size(); i-- > 0;) t.order.push_back(int(i));
    m.codecs.push_back(t);
  }
  Codec bytes = codecOf(Codec::Kind::Bytes);
  bytes.bigEndian = m.dtype.bigEndian;
  m.codecs.push_back(bytes);
  const json& comp = field(j, "compressor", where);
  if (!comp.is_null()) {
    if (!comp.is_object()) fail(where, "compressor must be an object or null");
    const std::string id = stringField(comp, "id", where);
    if (id == "blosc") {
      m.codecs.push_back(codecOf(Codec::Kind::Blosc));
    } else if (id == "zstd") {
      m.codecs.push_back(codecOf(Codec::Kind::Zstd));
    } else if (id == "gzip") {
      m.codecs.push_back(codecOf(Codec::Kind::Gzip));
    } else if (id == "zlib") {
      m.codecs.push_back(codecOf(Codec::Kind::Zlib));
    } else {
      fail(where, "unsupported compressor '" + id + "' (blosc, zstd, gzip, zlib or null)");
    }
  }
  return m;
}

ArrayMeta parseZarrJsonV3(const std::string& text, const std::string& where) {
  const json j = parseJson(text, where);
  ArrayMeta m;
  const json& format = field(j, "zarr_format", where);
  if (!format.is_number_integer() || format.get<int>() != 3) fail(where, "zarr_format must be 3, got " + format.dump());
  m.zarrFormat = 3;
  const std::string node = stringField(j, "node_type", where);
  if (node != "array") fail(where, "node_type is '" + node + "', expected 'array'");
  m.shape = uintList(field(j, "shape", where), "shape", where, false);
  m.dtype = parseV3Dtype(field(j, "data_type", where), where);
  // "Chunk grids": regular only.
  const json& grid = field(j, "chunk_grid", where);
  if (!grid.is_object()) fail(where, "chunk_grid must be an object");
  const std::string gridName = stringField(grid, "name", where);
  if (gridName != "regular") fail(where, "unsupported chunk_grid '" + gridName + "' (regular only)");
  m.chunks = uintList(field(field(grid, "configuration", where), "chunk_shape", where), "chunk_shape", where, true);
  // "Chunk key encoding": default ("c/1/2/3") or v2 ("1.2.3").
  const json& keys = field(j, "chunk_key_encoding", where);
  if (!keys.is_object()) fail(where, "chunk_key_encoding must be an object");
  const std::string keyName = stringField(keys, "name", where);
  if (keyName == "default") {
    m.defaultKeys = true;
    m.separator = '/';
  } else if (keyName == "v2") {
    m.separator = '.';
  } else {
    fail(where, "unsupported chunk_key_encoding '" + keyName + "'");
  }
  if (keys.contains("configuration") && keys["configuration"].contains("separator")) {
    const std::string sep = stringField(keys["configuration"], "separator", where);
    if (sep != "." && sep != "/") fail(where, "chunk key separator must be '.' or '/', got '" + sep + "'");
    m.separator = sep[0];
  }
  m.fill = parseFill(field(j, "fill_value", where), m.dtype, where);
  m.codecs = parseV3Chain(field(j, "codecs", where), where, 0);
  if (j.contains("dimension_names") && j["dimension_names"].is_array()) {
    for (const json& d : j["dimension_names"]) m.dimensionNames.push_back(d.is_string() ? d.get<std::string>() : "");
  }
  checkRank(m, where);
  const std::size_t n = m.shape.size();
  // Check transposes are permutations and a sharding codec's inner chunk divides the shard.
  auto checkChain = [&](const std::vector<Codec>& chain, const std::vector<std::uint64_t>& chunk) {
    for (const Codec& c : chain) {
      if (c.kind == Codec::Kind::Transpose) {
        std::vector<bool> seen(n, false);
        if (c.order.size() != n) fail(where, "transpose order has the wrong number of axes");
        for (int a : c.order) {
          if (a < 0 || std::size_t(a) >= n || seen[std::size_t(a)]) fail(where, "transpose order is not a permutation");
          seen[std::size_t(a)] = true;
        }
      }
      if (c.kind == Codec::Kind::Sharding) {
        if (c.innerChunk.size() != n) fail(where, "sharding chunk_shape has the wrong number of dimensions");
        for (std::size_t i = 0; i < n; ++i) {
          if (chunk[i] % c.innerChunk[i] != 0) fail(where, "sharding chunk_shape does not divide the shard shape");
        }
        if (chain.size() != 1) {
          fail(where, "sharding_indexed must be the array's only codec (no transpose or compressor beside it)");
        }
      }
    }
  };
  checkChain(m.codecs, m.chunks);
  for (const Codec& c : m.codecs) {
    if (c.kind == Codec::Kind::Sharding) checkChain(c.inner, c.innerChunk);
  }
  return m;
}

std::string chunkKey(const ArrayMeta& meta, const std::string& arrayPath, const std::vector<std::uint64_t>& coords) {
  std::string key = arrayPath;
  if (meta.defaultKeys) {
    key += 'c';
    for (std::uint64_t c : coords) {
      key += meta.separator;
      key += std::to_string(c);
    }
    return key;
  }
  for (std::size_t i = 0; i < coords.size(); ++i) {
    if (i > 0) key += meta.separator;
    key += std::to_string(coords[i]);
  }
  return key;
}

}  // namespace unfurl::volume::zarr
