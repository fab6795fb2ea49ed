// PLY reader and writer: ascii, binary little endian and binary big endian.
//
// The header is parsed line by line with StreamReader; the body is streamed (binary: through a
// chunk buffer filled with StreamReader::read, ascii: one element per line). Every element count
// the header declares is checked against the bytes left in the file before anything is allocated.

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::segment {
namespace {

namespace fs = std::filesystem;

/// Lists longer than this are rejected as corrupt (no real polygon or attribute list is that long).
constexpr std::int64_t kMaxListLength = 1'000'000;
/// Binary bodies are read through a buffer of this size.
constexpr std::size_t kBinaryChunk = std::size_t(1) << 20;
/// Progress is reported every this many ascii lines.
constexpr std::uint64_t kAsciiProgressLines = std::uint64_t(1) << 16;

enum class PlyType : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

struct PlyTypeName {
  std::string_view name;
  PlyType type;
};

constexpr PlyTypeName kTypeNames[] = {
    {"char", PlyType::Int8},       {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
    {"uint8", PlyType::UInt8},     {"short", PlyType::Int16},     {"int16", PlyType::Int16},
    {"ushort", PlyType::UInt16},   {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
    {"int32", PlyType::Int32},     {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
    {"float", PlyType::Float32},   {"float32", PlyType::Float32}, {"double", PlyType::Float64},
    {"float64", PlyType::Float64},
};

std::optional<PlyType> parseType(std::string_view name) {
  for (const auto& entry : kTypeNames)
    if (entry.name == name) return entry.type;
  return std::nullopt;
}

std::size_t typeSize(PlyType type) {
  switch (type) {
    case PlyType::Int8:
    case PlyType::UInt8: return 1;
    case PlyType::Int16:
    case PlyType::UInt16: return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
  }
  return 0;
}

bool isIntegerType(PlyType type) { return type != PlyType::Float32 && type != PlyType::Float64; }

const char* typeName(PlyType type) {
  switch (type) {
    case PlyType::Int8: return "char";
    case PlyType::UInt8: return "uchar";
    case PlyType::Int16: return "short";
    case PlyType::UInt16: return "ushort";
    case PlyType::Int32: return "int";
    case PlyType::UInt32: return "uint";
    case PlyType::Float32: return "float";
    case PlyType::Float64: return "double";
  }
  return "?";
}

void integerRange(PlyType type, std::int64_t& lo, std::int64_t& hi) {
  switch (type) {
    case PlyType::Int8: lo = -128, hi = 127; return;
    case PlyType::UInt8: lo = 0, hi = 255; return;
    case PlyType::Int16: lo = -32768, hi = 32767; return;
    case PlyType::UInt16: lo = 0, hi = 65535; return;
    case PlyType::Int32:
      lo = std::numeric_limits<std::int32_t>::min(), hi = std::numeric_limits<std::int32_t>::max();
      return;
    case PlyType::UInt32: lo = 0, hi = std::numeric_limits<std::uint32_t>::max(); return;
    default: lo = std::numeric_limits<std::int64_t>::min(), hi = std::numeric_limits<std::int64_t>::max(); return;
  }
}

enum class PlyFormat { Ascii, BinaryLittleEndian, BinaryBigEndian };

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Float32;  ///< the item type for lists
  bool isList = false;
  PlyType countType = PlyType::UInt8;
  std::size_t headerLine = 0;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  std::size_t headerLine = 0;

  /// Fewest bytes one entry takes in a binary body (empty lists).
  std::uint64_t minBinarySize() const {
    std::uint64_t size = 0;
    for (const auto& p : properties) size += p.isList ? typeSize(p.countType) : typeSize(p.type);
    return size;
  }
  /// Fewest bytes one entry takes in an ascii body: one character and one separator per value.
  std::uint64_t minAsciiSize() const { return 2 * std::uint64_t(properties.size()); }
};

struct PlyHeader {
  PlyFormat format = PlyFormat::Ascii;
  std::vector<PlyElement> elements;
};

bool isBlank(std::string_view text) {
  std::string_view rest = text;
  return nextToken(rest).empty();
}

PlyHeader parseHeader(StreamReader& in) {
  std::string_view line;
  if (!in.nextLine(line)) throw InvalidInputError(fileMessage(in.path(), "empty file (expected a PLY header)"));
  {
    std::string_view rest = line;
    const std::string_view magic = nextToken(rest);
    if (magic != "ply" || !isBlank(rest)) {
      in.failAtLine("not a PLY file: expected 'ply' on the first line, found " + quoteToken(line));
    }
  }
  PlyHeader header;
  bool haveFormat = false;
  for (;;) {
    if (!in.nextLine(line)) {
      throw InvalidInputError(lineMessage(in.path(), in.lineNumber(),
                                          "the PLY header has no 'end_header' line before the end of the file"));
    }
    std::string_view rest = line;
    const std::string_view keyword = nextToken(rest);
    if (keyword.empty()) continue;  // blank header line
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      if (!isBlank(rest)) in.failAtLine("unexpected text after 'end_header': " + quoteToken(rest));
      break;
    }
    if (keyword == "format") {
      if (haveFormat) in.failAtLine("second 'format' line");
      const std::string_view name = nextToken(rest);
      const std::string_view version = nextToken(rest);
      if (name == "ascii") {
        header.format = PlyFormat::Ascii;
      } else if (name == "binary_little_endian") {
        header.format = PlyFormat::BinaryLittleEndian;
      } else if (name == "binary_big_endian") {
        header.format = PlyFormat::BinaryBigEndian;
      } else {
        in.failAtLine("unknown PLY format " + quoteToken(name) +
                      " (expected ascii, binary_little_endian or binary_big_endian)");
      }
      if (version != "1.0" && version != "1") in.failAtLine("unsupported PLY version " + quoteToken(version));
      if (!isBlank(rest)) in.failAtLine("unexpected text after the format: " + quoteToken(rest));
      haveFormat = true;
      continue;
    }
    if (keyword == "element") {
      PlyElement element;
      const std::string_view name = nextToken(rest);
      const std::string_view count = nextToken(rest);
      if (name.empty() || count.empty() || !isBlank(rest)) {
        in.failAtLine("expected 'element <name> <count>', found " + quoteToken(line));
      }
      if (!parseNumber(count, element.count)) {
        in.failAtLine("element '" + std::string(name) + "': count " + quoteToken(count) +
                      " is not a non-negative integer");
      }
      for (const auto& e : header.elements) {
        if (e.name == name) {
          in.failAtLine("element '" + std::string(name) + "' declared twice (first on line " +
                        std::to_string(e.headerLine) + ")");
        }
      }
      element.name = std::string(name);
      element.headerLine = in.lineNumber();
      header.elements.push_back(std::move(element));
      continue;
    }
    if (keyword == "property") {
      if (header.elements.empty()) in.failAtLine("'property' line before any 'element' line");
      PlyElement& element = header.elements.back();
      PlyProperty property;
      property.headerLine = in.lineNumber();
      std::string_view typeToken = nextToken(rest);
      if (typeToken == "list") {
        property.isList = true;
        const std::string_view countToken = nextToken(rest);
        const auto countType = parseType(countToken);
        if (!countType) in.failAtLine("unknown list count type " + quoteToken(countToken));
        if (!isIntegerType(*countType)) {
          in.failAtLine("list count type '" + std::string(countToken) + "' is not an integer type");
        }
        property.countType = *countType;
        typeToken = nextToken(rest);
      }
      const auto type = parseType(typeToken);
      if (!type) in.failAtLine("unknown property type " + quoteToken(typeToken));
      property.type = *type;
      const std::string_view name = nextToken(rest);
      if (name.empty()) in.failAtLine("property without a name");
      if (!isBlank(rest)) in.failAtLine("unexpected text after the property name: " + quoteToken(rest));
      for (const auto& p : element.properties) {
        if (p.name == name) {
          in.failAtLine("property '" + std::string(name) + "' declared twice in element '" + element.name + "'");
        }
      }
      property.name = std::string(name);
      element.properties.push_back(std::move(property));
      continue;
    }
    in.failAtLine("unknown PLY header keyword " + quoteToken(keyword));
  }
  if (!haveFormat) in.failAtLine("the PLY header has no 'format' line");
  return header;
}

// --- what the reader does with each property -----------------------------------------------------

enum class Role : std::uint8_t { Skip, X, Y, Z, NX, NY, NZ, U, V, Indices };

struct ElementLayout {
  std::vector<Role> roles;  ///< one per property
  bool hasNormals = false;
  bool hasUvs = false;
};

int findProperty(const PlyElement& element, std::string_view name) {
  for (std::size_t i = 0; i < element.properties.size(); ++i)
    if (element.properties[i].name == name) return int(i);
  return -1;
}

ElementLayout vertexLayout(const fs::path& path, const PlyElement& vertex, std::vector<std::string>& warnings) {
  ElementLayout layout;
  layout.roles.assign(vertex.properties.size(), Role::Skip);
  const auto scalar = [&](std::string_view name) {
    const int i = findProperty(vertex, name);
    if (i >= 0 && vertex.properties[std::size_t(i)].isList) {
      throw InvalidInputError(lineMessage(path, vertex.properties[std::size_t(i)].headerLine,
                                          "vertex property '" + std::string(name) + "' is a list, expected a number"));
    }
    return i;
  };
  const char* coordinates[3] = {"x", "y", "z"};
  const Role coordinateRoles[3] = {Role::X, Role::Y, Role::Z};
  for (int k = 0; k < 3; ++k) {
    const int i = scalar(coordinates[k]);
    if (i < 0) {
      throw InvalidInputError(lineMessage(path, vertex.headerLine,
                                          std::string("element 'vertex' has no '") + coordinates[k] + "' property"));
    }
    layout.roles[std::size_t(i)] = coordinateRoles[k];
  }
  const int nx = scalar("nx"), ny = scalar("ny"), nz = scalar("nz");
  if (nx >= 0 && ny >= 0 && nz >= 0) {
    layout.roles[std::size_t(nx)] = Role::NX;
    layout.roles[std::size_t(ny)] = Role::NY;
    layout.roles[std::size_t(nz)] = Role::NZ;
    layout.hasNormals = true;
  } else if (nx >= 0 || ny >= 0 || nz >= 0) {
    warnings.push_back(fileMessage(path, "ignored incomplete vertex normals (need all of nx, ny, nz)"));
  }
  static constexpr std::pair<std::string_view, std::string_view> kUvNames[] = {
      {"u", "v"}, {"s", "t"}, {"texture_u", "texture_v"}, {"texture_s", "texture_t"}};
  for (const auto& [uName, vName] : kUvNames) {
    const int u = scalar(uName), v = scalar(vName);
    if (u >= 0 && v >= 0) {
      layout.roles[std::size_t(u)] = Role::U;
      layout.roles[std::size_t(v)] = Role::V;
      layout.hasUvs = true;
      break;
    }
  }
  return layout;
}

ElementLayout faceLayout(const fs::path& path, const PlyElement& face) {
  ElementLayout layout;
  layout.roles.assign(face.properties.size(), Role::Skip);
  int i = findProperty(face, "vertex_indices");
  if (i < 0) i = findProperty(face, "vertex_index");
  if (i < 0) {
    throw InvalidInputError(
        lineMessage(path, face.headerLine, "element 'face' has no 'vertex_indices' or 'vertex_index' list"));
  }
  const PlyProperty& p = face.properties[std::size_t(i)];
  if (!p.isList) {
    throw InvalidInputError(lineMessage(path, p.headerLine, "face property '" + p.name + "' must be a list"));
  }
  if (!isIntegerType(p.type)) {
    throw InvalidInputError(lineMessage(
        path, p.headerLine,
        "face property '" + p.name + "' has " + typeName(p.type) + " items; vertex indices must be integers"));
  }
  layout.roles[std::size_t(i)] = Role::Indices;
  return layout;
}

// --- the mesh being built --------------------------------------------------------------------------

/// Index into Builder values for the roles X..V.
constexpr std::size_t valueSlot(Role role) { return std::size_t(role) - std::size_t(Role::X); }
constexpr std::size_t kValueSlots = 8;

struct Builder {
  Mesh mesh;
  std::uint64_t vertexCount = 0;  ///< declared in the header, so known before any data is read
  bool hasNormals = false, hasUvs = false;
  bool badNormals = false, badUvs = false;
  std::vector<std::int64_t> corners;  ///< vertex indices of the face being read

  /// `fail(what)` throws an InvalidInputError naming the element's line or byte offset.
  template <typename Fail>
  void addVertex(std::uint64_t index, const double (&v)[kValueSlots], Fail&& fail) {
    const Vec3d p{v[0], v[1], v[2]};
    if (!isFinite(p)) fail("vertex " + std::to_string(index) + " has a non-finite coordinate");
    mesh.positions.push_back(p);
    if (hasNormals) {
      const Vec3d n{v[3], v[4], v[5]};
      badNormals = badNormals || !isFinite(n);
      mesh.normals.push_back(n);
    }
    if (hasUvs) {
      const Vec2d uv{v[6], v[7]};
      badUvs = badUvs || !isFinite(uv);
      mesh.uvs.push_back(uv);
    }
  }

  template <typename Fail>
  void addFace(std::uint64_t index, Fail&& fail) {
    const std::size_t n = corners.size();
    if (n < 3) {
      fail("face " + std::to_string(index) + " has " + std::to_string(n) + " vertices; a face needs at least 3");
    }
    for (const std::int64_t c : corners) {
      if (c < 0)
        fail("face " + std::to_string(index) + " references vertex " + std::to_string(c) + " (negative index)");
      if (std::uint64_t(c) >= vertexCount) {
        fail("face " + std::to_string(index) + " references vertex " + std::to_string(c) + ", but the file has " +
             std::to_string(vertexCount) + " vertices");
      }
    }
    for (std::size_t i = 1; i + 1 < n; ++i) {
      mesh.faces.push_back({std::uint32_t(corners[0]), std::uint32_t(corners[i]), std::uint32_t(corners[i + 1])});
    }
  }
};

// --- binary body ------------------------------------------------------------------------------------

template <typename T>
T load(const char* p, bool swap) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) std::reverse(bytes, bytes + sizeof(T));
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

double decodeReal(const char* p, PlyType type, bool swap) {
  switch (type) {
    case PlyType::Int8: return load<std::int8_t>(p, false);
    case PlyType::UInt8: return load<std::uint8_t>(p, false);
    case PlyType::Int16: return load<std::int16_t>(p, swap);
    case PlyType::UInt16: return load<std::uint16_t>(p, swap);
    case PlyType::Int32: return load<std::int32_t>(p, swap);
    case PlyType::UInt32: return load<std::uint32_t>(p, swap);
    case PlyType::Float32: return load<float>(p, swap);
    case PlyType::Float64: return load<double>(p, swap);
  }
  return 0.0;
}

/// Only for integer types (the header parser guarantees it for counts and indices).
std::int64_t decodeInteger(const char* p, PlyType type, bool swap) {
  switch (type) {
    case PlyType::Int8: return load<std::int8_t>(p, false);
    case PlyType::UInt8: return load<std::uint8_t>(p, false);
    case PlyType::Int16: return load<std::int16_t>(p, swap);
    case PlyType::UInt16: return load<std::uint16_t>(p, swap);
    case PlyType::Int32: return load<std::int32_t>(p, swap);
    case PlyType::UInt32: return load<std::uint32_t>(p, swap);
    case PlyType::Float32:
    case PlyType::Float64: break;
  }
  return 0;
}

/// A chunk buffer over the binary body: take(n) hands out n contiguous bytes or nullptr at the end.
class BinaryInput {
public:
  // A small body gets a small buffer (refill() grows it when an entry needs more).
  BinaryInput(StreamReader& in, const Progress& progress)
      : m_in(in),
        m_progress(progress),
        m_buffer(std::size_t(std::clamp<std::uint64_t>(in.remaining(), 64, kBinaryChunk))) {}

  const char* take(std::size_t n) {
    if (m_end - m_pos < n && !refill(n)) return nullptr;
    const char* p = m_buffer.data() + m_pos;
    m_pos += n;
    return p;
  }
  std::uint64_t offset() const { return m_in.offset() - (m_end - m_pos); }
  std::uint64_t remaining() const { return m_in.remaining() + (m_end - m_pos); }

private:
  bool refill(std::size_t n) {
    const std::size_t have = m_end - m_pos;
    std::memmove(m_buffer.data(), m_buffer.data() + m_pos, have);
    m_pos = 0;
    m_end = have;
    if (m_buffer.size() < n) m_buffer.resize(n);
    const std::size_t want = std::size_t(std::min<std::uint64_t>(m_buffer.size() - m_end, m_in.remaining()));
    if (want > 0) {
      m_in.read(m_buffer.data() + m_end, want, "PLY data");
      m_end += want;
    }
    if (m_in.fileSize() > 0) m_progress.report(double(m_in.offset()) / double(m_in.fileSize()), "reading PLY");
    return m_end - m_pos >= n;
  }

  StreamReader& m_in;
  const Progress& m_progress;
  std::vector<char> m_buffer;
  std::size_t m_pos = 0, m_end = 0;
};

void readBinaryBody(StreamReader& in, const PlyHeader& header, const std::vector<const ElementLayout*>& layouts,
                    std::size_t vertexElement, std::size_t faceElement, Builder& builder, const Progress& progress,
                    std::vector<std::string>& warnings) {
  const bool fileBigEndian = header.format == PlyFormat::BinaryBigEndian;
  const bool swap = fileBigEndian != (std::endian::native == std::endian::big);
  BinaryInput input(in, progress);
  for (std::size_t ei = 0; ei < header.elements.size(); ++ei) {
    const PlyElement& element = header.elements[ei];
    if (element.properties.empty()) continue;
    const ElementLayout* layout = layouts[ei];
    const bool isVertex = ei == vertexElement, isFace = ei == faceElement;
    for (std::uint64_t k = 0; k < element.count; ++k) {
      const std::uint64_t start = input.offset();
      const auto fail = [&](const std::string& what) { throw InvalidInputError(byteMessage(in.path(), start, what)); };
      const auto truncated = [&] {
        fail("file is truncated: " + element.name + " " + std::to_string(k) + " of " + std::to_string(element.count) +
             " is incomplete (the file ends at byte " + std::to_string(in.fileSize()) + ")");
      };
      double values[kValueSlots] = {};
      for (std::size_t pi = 0; pi < element.properties.size(); ++pi) {
        const PlyProperty& property = element.properties[pi];
        const Role role = layout ? layout->roles[pi] : Role::Skip;
        if (!property.isList) {
          const char* p = input.take(typeSize(property.type));
          if (!p) truncated();
          if (role != Role::Skip) values[valueSlot(role)] = decodeReal(p, property.type, swap);
          continue;
        }
        const char* p = input.take(typeSize(property.countType));
        if (!p) truncated();
        const std::int64_t n = decodeInteger(p, property.countType, swap);
        if (n < 0 || n > kMaxListLength) {
          fail(element.name + " " + std::to_string(k) + ": list '" + property.name + "' has " + std::to_string(n) +
               " items (expected 0 to " + std::to_string(kMaxListLength) + ")");
        }
        const std::size_t itemSize = typeSize(property.type);
        const char* items = input.take(std::size_t(n) * itemSize);
        if (!items) truncated();
        if (role == Role::Indices) {
          builder.corners.resize(std::size_t(n));
          for (std::size_t i = 0; i < std::size_t(n); ++i) {
            builder.corners[i] = decodeInteger(items + i * itemSize, property.type, swap);
          }
        }
      }
      if (isVertex) builder.addVertex(k, values, fail);
      if (isFace) builder.addFace(k, fail);
    }
  }
  if (const std::uint64_t extra = input.remaining(); extra > 0) {
    warnings.push_back(
        byteMessage(in.path(), input.offset(), "ignored " + std::to_string(extra) + " bytes after the last element"));
  }
}

// --- ascii body ------------------------------------------------------------------------------------

bool parseInteger(std::string_view token, PlyType type, std::int64_t& value) {
  if (!parseNumber(token, value)) {
    // Some writers print integral values of integer properties as "3.0".
    double d = 0.0;
    if (!parseNumber(token, d) || !(std::abs(d) < 9.0e15) || d != std::trunc(d)) return false;
    value = std::int64_t(d);
  }
  std::int64_t lo = 0, hi = 0;
  integerRange(type, lo, hi);
  return value >= lo && value <= hi;
}

bool parseReal(std::string_view token, PlyType type, double& value) {
  if (isIntegerType(type)) {
    std::int64_t i = 0;
    if (!parseInteger(token, type, i)) return false;
    value = double(i);
    return true;
  }
  if (type == PlyType::Float32) {
    float f = 0.0f;
    if (!parseNumber(token, f)) return false;
    value = f;
    return true;
  }
  return parseNumber(token, value);
}

void readAsciiBody(StreamReader& in, const PlyHeader& header, const std::vector<const ElementLayout*>& layouts,
                   std::size_t vertexElement, std::size_t faceElement, Builder& builder, const Progress& progress) {
  const auto fail = [&](const std::string& what) { in.failAtLine(what); };
  std::string_view line;
  std::uint64_t elementsRead = 0;
  for (std::size_t ei = 0; ei < header.elements.size(); ++ei) {
    const PlyElement& element = header.elements[ei];
    if (element.properties.empty()) continue;
    const ElementLayout* layout = layouts[ei];
    const bool isVertex = ei == vertexElement, isFace = ei == faceElement;
    for (std::uint64_t k = 0; k < element.count; ++k) {
      bool got = false;
      while ((got = in.nextLine(line)) && isBlank(line)) {
      }
      if (!got) {
        throw InvalidInputError(lineMessage(in.path(), in.lineNumber(),
                                            "file ends after " + std::to_string(k) + " of " +
                                                std::to_string(element.count) + " '" + element.name + "' entries"));
      }
      if (++elementsRead % kAsciiProgressLines == 0 && in.fileSize() > 0) {
        progress.report(double(in.offset()) / double(in.fileSize()), "reading PLY");
      }
      const auto what = [&] { return element.name + " " + std::to_string(k); };
      const auto nextValue = [&](std::string_view& rest, const PlyProperty& property) {
        const std::string_view token = nextToken(rest);
        if (token.empty()) fail("too few values for " + what() + ": property '" + property.name + "' is missing");
        return token;
      };
      std::string_view rest = line;
      double values[kValueSlots] = {};
      for (std::size_t pi = 0; pi < element.properties.size(); ++pi) {
        const PlyProperty& property = element.properties[pi];
        const Role role = layout ? layout->roles[pi] : Role::Skip;
        if (!property.isList) {
          const std::string_view token = nextValue(rest, property);
          double value = 0.0;
          if (!parseReal(token, property.type, value)) {
            fail(what() + ": property '" + property.name + "': " + quoteToken(token) + " is not a valid " +
                 typeName(property.type));
          }
          if (role != Role::Skip) values[valueSlot(role)] = value;
          continue;
        }
        const std::string_view countToken = nextValue(rest, property);
        std::int64_t n = 0;
        if (!parseInteger(countToken, property.countType, n)) {
          fail(what() + ": list '" + property.name + "': count " + quoteToken(countToken) + " is not a valid " +
               typeName(property.countType));
        }
        if (n < 0 || n > kMaxListLength) {
          fail(what() + ": list '" + property.name + "' has " + std::to_string(n) + " items (expected 0 to " +
               std::to_string(kMaxListLength) + ")");
        }
        if (role == Role::Indices) builder.corners.resize(std::size_t(n));
        for (std::int64_t i = 0; i < n; ++i) {
          const std::string_view token = nextValue(rest, property);
          if (role == Role::Indices) {
            if (!parseInteger(token, property.type, builder.corners[std::size_t(i)])) {
              fail(what() + ": vertex index " + quoteToken(token) + " is not a valid " + typeName(property.type));
            }
          } else {
            double value = 0.0;
            if (!parseReal(token, property.type, value)) {
              fail(what() + ": list '" + property.name + "': " + quoteToken(token) + " is not a valid " +
                   typeName(property.type));
            }
          }
        }
      }
      if (!isBlank(rest)) {
        fail("unexpected value " + quoteToken(nextToken(rest)) + " after the " +
             std::to_string(element.properties.size()) + " properties of " + what());
      }
      if (isVertex) builder.addVertex(k, values, fail);
      if (isFace) builder.addFace(k, fail);
    }
  }
  while (in.nextLine(line)) {
    if (!isBlank(line)) fail("unexpected data after the last element: " + quoteToken(line));
  }
}

/// Checks the declared counts against the bytes left in the file (before anything is allocated).
void checkDeclaredSizes(const StreamReader& in, const PlyHeader& header) {
  const bool ascii = header.format == PlyFormat::Ascii;
  const std::uint64_t available = in.remaining() + (ascii ? 1 : 0);  // the last ascii line may lack "\n"
  std::uint64_t needed = 0;
  for (const PlyElement& element : header.elements) {
    const std::uint64_t size = ascii ? element.minAsciiSize() : element.minBinarySize();
    if (size == 0 || element.count == 0) continue;
    if (element.count > (available - std::min(needed, available)) / size) {
      throw InvalidInputError(
          lineMessage(in.path(), element.headerLine,
                      "element '" + element.name + "' declares " + std::to_string(element.count) +
                          " entries of at least " + std::to_string(size) + " bytes each, but only " +
                          std::to_string(in.remaining()) + " bytes follow the header" +
                          (needed > 0 ? " (and earlier elements need " + std::to_string(needed) + ")" : "")));
    }
    needed += element.count * size;
  }
}

// --- writing ---------------------------------------------------------------------------------------

class PlySink {
public:
  PlySink(AtomicFile& file, bool swap) : m_file(file), m_swap(swap) { m_buffer.reserve(kBinaryChunk + 64); }

  template <typename T>
  void binary(T value) {
    unsigned char bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof(T));
    if (m_swap) std::reverse(bytes, bytes + sizeof(T));
    m_buffer.insert(m_buffer.end(), bytes, bytes + sizeof(T));
    maybeFlush();
  }
  template <typename T>
  void number(T value, char separator) {
    char text[64];
    const auto result = std::to_chars(text, text + sizeof(text), value);
    m_buffer.insert(m_buffer.end(), text, result.ptr);
    m_buffer.push_back(separator);
    maybeFlush();
  }
  void text(std::string_view s) {
    m_buffer.insert(m_buffer.end(), s.begin(), s.end());
    maybeFlush();
  }
  void flush() {
    m_file.write(m_buffer.data(), m_buffer.size());
    m_buffer.clear();
  }

private:
  void maybeFlush() {
    if (m_buffer.size() >= kBinaryChunk) flush();
  }
  AtomicFile& m_file;
  bool m_swap;
  std::vector<char> m_buffer;
};

}  // namespace

ReadResult readPly(const std::filesystem::path& path, const ReadOptions& options) {
  StreamReader in(path);
  ReadResult result;
  result.format = MeshFormat::Ply;
  const PlyHeader header = parseHeader(in);

  std::size_t vertexElement = header.elements.size(), faceElement = header.elements.size();
  for (std::size_t i = 0; i < header.elements.size(); ++i) {
    if (header.elements[i].name == "vertex") vertexElement = i;
    if (header.elements[i].name == "face") faceElement = i;
  }
  if (vertexElement == header.elements.size()) {
    throw InvalidInputError(fileMessage(path, "the PLY header declares no 'vertex' element"));
  }
  if (faceElement == header.elements.size()) {
    throw InvalidInputError(fileMessage(path, "no faces: the PLY header declares no 'face' element"));
  }
  const PlyElement& vertex = header.elements[vertexElement];
  const PlyElement& face = header.elements[faceElement];
  if (face.count == 0)
    throw InvalidInputError(lineMessage(path, face.headerLine, "no faces: element 'face' has count 0"));
  const ElementLayout vertexRoles = vertexLayout(path, vertex, result.warnings);
  const ElementLayout faceRoles = faceLayout(path, face);
  std::vector<const ElementLayout*> layouts(header.elements.size(), nullptr);
  layouts[vertexElement] = &vertexRoles;
  layouts[faceElement] = &faceRoles;

  checkDeclaredSizes(in, header);
  if (vertex.count > std::numeric_limits<std::uint32_t>::max()) {
    throw OutOfMemoryError(
        lineMessage(path, vertex.headerLine, std::to_string(vertex.count) + " vertices exceed the 32-bit index limit"));
  }

  Builder builder;
  builder.vertexCount = vertex.count;
  builder.hasNormals = vertexRoles.hasNormals;
  builder.hasUvs = vertexRoles.hasUvs;
  try {
    builder.mesh.positions.reserve(std::size_t(vertex.count));
    if (builder.hasNormals) builder.mesh.normals.reserve(std::size_t(vertex.count));
    if (builder.hasUvs) builder.mesh.uvs.reserve(std::size_t(vertex.count));
    builder.mesh.faces.reserve(std::size_t(face.count));
    if (header.format == PlyFormat::Ascii) {
      readAsciiBody(in, header, layouts, vertexElement, faceElement, builder, options.progress);
    } else {
      readBinaryBody(in, header, layouts, vertexElement, faceElement, builder, options.progress, result.warnings);
    }
  } catch (const std::bad_alloc&) {
    throw OutOfMemoryError(fileMessage(path, "not enough memory for " + std::to_string(vertex.count) +
                                                 " vertices and " + std::to_string(face.count) + " faces"));
  }
  if (builder.badNormals) {
    builder.mesh.normals.clear();
    result.warnings.push_back(fileMessage(path, "dropped the vertex normals: some are not finite"));
  }
  if (builder.badUvs) {
    builder.mesh.uvs.clear();
    result.warnings.push_back(fileMessage(path, "dropped the vertex uvs: some are not finite"));
  }
  options.progress.report(1.0, "reading PLY");
  result.mesh = std::move(builder.mesh);
  result.sourceFaces = std::size_t(face.count);
  return result;
}

void writePly(const std::filesystem::path& path, const Mesh& mesh, const PlyWriteOptions& options) {
  mesh.validate(path.string());
  const bool doubles = options.doublePrecision;
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3d p = mesh.positions[i];
    const bool finite =
        doubles ? isFinite(p) : std::isfinite(float(p.x)) && std::isfinite(float(p.y)) && std::isfinite(float(p.z));
    if (!finite) {
      throw InvalidInputError(fileMessage(path, "vertex " + std::to_string(i) + " has a coordinate that is not finite" +
                                                    (doubles ? "" : " as a float")));
    }
  }
  if (mesh.positions.size() > std::numeric_limits<std::uint32_t>::max()) {
    throw InvalidInputError(fileMessage(path, "too many vertices for a PLY with 32-bit indices"));
  }
  const bool signedIndices = mesh.positions.size() <= std::size_t(std::numeric_limits<std::int32_t>::max());

  std::string header = "ply\nformat ";
  switch (options.encoding) {
    case PlyEncoding::BinaryLittleEndian: header += "binary_little_endian"; break;
    case PlyEncoding::BinaryBigEndian: header += "binary_big_endian"; break;
    case PlyEncoding::Ascii: header += "ascii"; break;
  }
  header += " 1.0\ncomment written by unfurl ";
  header += versionString();
  header += "\nelement vertex " + std::to_string(mesh.positions.size()) + "\n";
  const std::string real = doubles ? "double" : "float";
  for (const char* name : {"x", "y", "z"}) header += "property " + real + " " + name + "\n";
  if (mesh.hasNormals())
    for (const char* name : {"nx", "ny", "nz"}) header += "property " + real + " " + name + "\n";
  if (mesh.hasUvs())
    for (const char* name : {"u", "v"}) header += "property " + real + " " + name + "\n";
  header += "element face " + std::to_string(mesh.faces.size()) + "\n";
  header += std::string("property list uchar ") + (signedIndices ? "int" : "uint") + " vertex_indices\nend_header\n";

  AtomicFile file(path);
  const bool ascii = options.encoding == PlyEncoding::Ascii;
  const bool bigEndian = options.encoding == PlyEncoding::BinaryBigEndian;
  PlySink sink(file, !ascii && bigEndian != (std::endian::native == std::endian::big));
  sink.text(header);

  const auto real1 = [&](double value, char separator) {
    if (ascii) {
      if (doubles) {
        sink.number(value, separator);
      } else {
        sink.number(float(value), separator);
      }
    } else if (doubles) {
      sink.binary(value);
    } else {
      sink.binary(float(value));
    }
  };
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const bool more = mesh.hasNormals() || mesh.hasUvs();
    const Vec3d p = mesh.positions[i];
    real1(p.x, ' ');
    real1(p.y, ' ');
    real1(p.z, more ? ' ' : '\n');
    if (mesh.hasNormals()) {
      const Vec3d n = mesh.normals[i];
      real1(n.x, ' ');
      real1(n.y, ' ');
      real1(n.z, mesh.hasUvs() ? ' ' : '\n');
    }
    if (mesh.hasUvs()) {
      real1(mesh.uvs[i].x, ' ');
      real1(mesh.uvs[i].y, '\n');
    }
  }
  for (const Face& f : mesh.faces) {
    if (ascii) {
      sink.text("3 ");
      sink.number(f[0], ' ');
      sink.number(f[1], ' ');
      sink.number(f[2], '\n');
    } else {
      sink.binary(std::uint8_t(3));
      for (const std::uint32_t index : f) {
        if (signedIndices) {
          sink.binary(std::int32_t(index));
        } else {
          sink.binary(index);
        }
      }
    }
  }
  sink.flush();
  file.commit();
}

}  // namespace unfurl::segment
