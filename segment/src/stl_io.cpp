// STL: binary and ascii reader (corners welded into shared vertices, exactly or within a
// tolerance) and writer (binary float32 or ascii, face normals).

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "mesh_io_common.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::segment {
namespace {

constexpr std::uint64_t kHeaderBytes = 80;
constexpr std::uint64_t kPrefixBytes = kHeaderBytes + 4;  // header + triangle count
constexpr std::uint64_t kTriangleBytes = 50;              // normal, 3 corners (float32 × 12), attribute
/// Triangles read or written per block.
constexpr std::size_t kBlockTriangles = std::size_t(1) << 14;
constexpr std::uint32_t kNoIndex = std::numeric_limits<std::uint32_t>::max();
/// Cell coordinates are clamped to this so that neighbour cells (±1) never overflow.
constexpr double kMaxCell = 1.0e18;

std::uint32_t loadU32(const unsigned char* p) {
  return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) | (std::uint32_t(p[3]) << 24);
}

void storeU32(unsigned char* p, std::uint32_t v) {
  p[0] = std::uint8_t(v);
  p[1] = std::uint8_t(v >> 8);
  p[2] = std::uint8_t(v >> 16);
  p[3] = std::uint8_t(v >> 24);
}

float loadF32(const unsigned char* p) { return std::bit_cast<float>(loadU32(p)); }
void storeF32(unsigned char* p, float v) { storeU32(p, std::bit_cast<std::uint32_t>(v)); }

std::uint64_t mix64(std::uint64_t x) {  // splitmix64 finalizer
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}

/// Open-addressing hash map from bit-identical float triples to vertex indices.
class CornerTable {
public:
  explicit CornerTable(std::size_t expected) {
    std::size_t capacity = 64;
    while (capacity < expected * 2) capacity *= 2;
    m_slots.assign(capacity, kNoIndex);
    m_keys.reserve(expected);
    m_values.reserve(expected);
  }

  /// The value stored for `key`, or kNoIndex.
  std::uint32_t find(const std::array<float, 3>& key) const {
    const std::size_t mask = m_slots.size() - 1;
    for (std::size_t s = hash(key) & mask;; s = (s + 1) & mask) {
      const std::uint32_t k = m_slots[s];
      if (k == kNoIndex) return kNoIndex;
      if (std::memcmp(m_keys[k].data(), key.data(), sizeof(key)) == 0) return m_values[k];
    }
  }

  /// Stores `value` for `key` (not present yet).
  void insert(const std::array<float, 3>& key, std::uint32_t value) {
    if ((m_keys.size() + 1) * 2 > m_slots.size()) grow();
    place(m_slots, std::uint32_t(m_keys.size()), key);
    m_keys.push_back(key);
    m_values.push_back(value);
  }

private:
  static std::uint64_t hash(const std::array<float, 3>& p) {
    const std::uint64_t a = std::bit_cast<std::uint32_t>(p[0]);
    const std::uint64_t b = std::bit_cast<std::uint32_t>(p[1]);
    const std::uint64_t c = std::bit_cast<std::uint32_t>(p[2]);
    return mix64((a << 32 | b) ^ mix64(c + 0x9e3779b97f4a7c15ULL));
  }

  static void place(std::vector<std::uint32_t>& slots, std::uint32_t k, const std::array<float, 3>& key) {
    const std::size_t mask = slots.size() - 1;
    std::size_t s = hash(key) & mask;
    while (slots[s] != kNoIndex) s = (s + 1) & mask;
    slots[s] = k;
  }

  void grow() {
    std::vector<std::uint32_t> slots(m_slots.size() * 2, kNoIndex);
    for (std::uint32_t k = 0; k < m_keys.size(); ++k) place(slots, k, m_keys[k]);
    m_slots.swap(slots);
  }

  std::vector<std::uint32_t> m_slots;  // index into m_keys, kNoIndex: empty
  std::vector<std::array<float, 3>> m_keys;
  std::vector<std::uint32_t> m_values;
};

/// Merges STL corners into shared vertices. Exact mode (tolerance 0): bit-identical float triples
/// (with -0 == +0) share a vertex. Tolerance mode: a corner joins the lowest-index earlier vertex
/// within `tolerance` (Euclidean distance), found through a hash grid of cell size 2·tolerance
/// (the 2×2×2 cells nearest to the corner cover the search ball); a corner seen before reuses
/// its earlier answer, which is still right because later vertices only get higher indices.
/// Vertex order is the order of first occurrence, so the result is deterministic.
/// Not thread-safe.
class VertexWelder {
public:
  VertexWelder(double tolerance, std::size_t expectedVertices)
      : m_tolerance(tolerance), m_cellSize(2.0 * tolerance), m_corners(expectedVertices) {
    if (m_tolerance > 0.0) {
      std::size_t capacity = 64;
      while (capacity < expectedVertices * 2) capacity *= 2;
      m_cells.assign(capacity, Cell{});
    }
    m_points.reserve(expectedVertices);
  }

  /// Index of the vertex of corner `p` (finite); false when no more vertices can be indexed.
  bool add(std::array<float, 3> p, std::uint32_t& index) {
    for (float& c : p) {
      if (c == 0.0f) c = 0.0f;  // -0 and +0 are the same position
    }
    index = m_corners.find(p);
    if (index != kNoIndex) return true;
    if (m_tolerance > 0.0) {
      index = findNear(p);
      if (index == kNoIndex) {
        if (!newVertex(p, index)) return false;
        insertIntoGrid(p, index);
      }
    } else if (!newVertex(p, index)) {
      return false;
    }
    m_corners.insert(p, index);
    return true;
  }

  std::vector<Vec3d> positions() const {
    std::vector<Vec3d> out(m_points.size());
    for (std::size_t i = 0; i < m_points.size(); ++i) out[i] = {m_points[i][0], m_points[i][1], m_points[i][2]};
    return out;
  }

private:
  struct Cell {
    std::int64_t x = 0, y = 0, z = 0;
    std::uint32_t head = kNoIndex;  // most recent vertex of the cell; kNoIndex: empty slot
  };

  static std::uint64_t hashCell(std::int64_t x, std::int64_t y, std::int64_t z) {
    return mix64(std::uint64_t(x) ^ mix64(std::uint64_t(y) ^ mix64(std::uint64_t(z))));
  }

  bool newVertex(const std::array<float, 3>& p, std::uint32_t& index) {
    if (m_points.size() >= kNoIndex) return false;
    index = std::uint32_t(m_points.size());
    m_points.push_back(p);
    return true;
  }

  /// Cell coordinate of c, and the first of the two cells along this axis that can hold points
  /// within the tolerance (the cell itself and its neighbour on the side of the nearer face).
  void cellRange(float c, std::int64_t& cell, std::int64_t& first) const {
    const double t = std::clamp(double(c) / m_cellSize, -kMaxCell, kMaxCell);
    const double f = std::floor(t);
    cell = std::int64_t(f);
    first = t - f < 0.5 ? cell - 1 : cell;
  }

  /// Slot of cell (x, y, z), or of the empty slot where it would go.
  std::size_t findCell(std::int64_t x, std::int64_t y, std::int64_t z) const {
    const std::size_t mask = m_cells.size() - 1;
    for (std::size_t s = hashCell(x, y, z) & mask;; s = (s + 1) & mask) {
      const Cell& cell = m_cells[s];
      if (cell.head == kNoIndex || (cell.x == x && cell.y == y && cell.z == z)) return s;
    }
  }

  std::uint32_t findNear(const std::array<float, 3>& p) const {
    std::int64_t cell[3], first[3];
    for (int k = 0; k < 3; ++k) cellRange(p[k], cell[k], first[k]);
    const double limit = m_tolerance * m_tolerance;
    std::uint32_t best = kNoIndex;
    for (std::int64_t z = first[2]; z <= first[2] + 1; ++z) {
      for (std::int64_t y = first[1]; y <= first[1] + 1; ++y) {
        for (std::int64_t x = first[0]; x <= first[0] + 1; ++x) {
          for (std::uint32_t v = m_cells[findCell(x, y, z)].head; v != kNoIndex; v = m_next[v]) {
            if (v > best) continue;
            const double ex = double(m_points[v][0]) - double(p[0]);
            const double ey = double(m_points[v][1]) - double(p[1]);
            const double ez = double(m_points[v][2]) - double(p[2]);
            if (ex * ex + ey * ey + ez * ez <= limit) best = v;
          }
        }
      }
    }
    return best;
  }

  void insertIntoGrid(const std::array<float, 3>& p, std::uint32_t index) {
    std::int64_t cell[3], first[3];
    for (int k = 0; k < 3; ++k) cellRange(p[k], cell[k], first[k]);
    Cell& slot = m_cells[findCell(cell[0], cell[1], cell[2])];
    if (slot.head == kNoIndex) {
      slot.x = cell[0];
      slot.y = cell[1];
      slot.z = cell[2];
      ++m_usedCells;
    }
    m_next.push_back(slot.head);
    slot.head = index;
    if (m_usedCells * 2 > m_cells.size()) growCells();
  }

  void growCells() {
    std::vector<Cell> old(m_cells.size() * 2);
    old.swap(m_cells);
    for (const Cell& cell : old) {
      if (cell.head != kNoIndex) m_cells[findCell(cell.x, cell.y, cell.z)] = cell;
    }
  }

  double m_tolerance;
  double m_cellSize;
  CornerTable m_corners;  // corner bits → vertex (every corner seen so far)
  std::vector<std::array<float, 3>> m_points;
  std::vector<Cell> m_cells;          // tolerance mode: hash grid
  std::vector<std::uint32_t> m_next;  // tolerance mode: next (older) vertex in the same cell
  std::size_t m_usedCells = 0;
};

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const char x = a[i] >= 'A' && a[i] <= 'Z' ? char(a[i] - 'A' + 'a') : a[i];
    if (x != b[i]) return false;
  }
  return true;
}

/// Welding can merge corners of one triangle; such triangles are kept (and reported), never
/// dropped silently.
void finishMesh(const VertexWelder& welder, ReadResult& result) {
  result.mesh.positions = welder.positions();
  result.sourceFaces = result.mesh.faces.size();
  std::size_t collapsed = 0;
  for (const Face& f : result.mesh.faces) collapsed += f[0] == f[1] || f[1] == f[2] || f[0] == f[2];
  if (collapsed > 0) {
    result.warnings.push_back(std::to_string(collapsed) +
                              " triangles have corners welded into the same vertex (kept; they are degenerate)");
  }
}

enum class StlKind { Binary, Ascii };

/// Binary when the size is exactly 84 + 50·count (even if the header starts with "solid"),
/// otherwise ascii if it starts with "solid" and looks like text; anything else is an error.
StlKind detectKind(const std::filesystem::path& path) {
  StreamReader reader(path);
  const std::uint64_t size = reader.fileSize();
  if (size == 0) throw InvalidInputError(fileMessage(path, "file is empty"));
  unsigned char prefix[kPrefixBytes];
  const std::size_t got = reader.readSome(prefix, sizeof(prefix));
  const bool hasCount = got == kPrefixBytes;
  const std::uint64_t count = hasCount ? loadU32(prefix + kHeaderBytes) : 0;
  const std::uint64_t expected = kPrefixBytes + kTriangleBytes * count;
  if (hasCount && size == expected) return StlKind::Binary;

  std::string_view text(reinterpret_cast<const char*>(prefix), got);
  const bool hasNul = text.find('\0') != std::string_view::npos;
  const std::size_t start = text.find_first_not_of(" \t\r\n");
  const bool solid =
      start != std::string_view::npos && text.size() - start >= 5 && iequals(text.substr(start, 5), "solid");
  if (solid && !hasNul) return StlKind::Ascii;
  if (!hasCount) {
    throw InvalidInputError(fileMessage(path, "not an STL file: " + std::to_string(size) +
                                                  " bytes are too few for binary STL, and it does not start with "
                                                  "'solid'"));
  }
  std::string what = "binary STL declares " + std::to_string(count) + " triangles (" + std::to_string(expected) +
                     " bytes), but the file has " + std::to_string(size) + " bytes";
  if (size < expected) {
    what += ": truncated inside triangle " + std::to_string((size - kPrefixBytes) / kTriangleBytes);
  } else {
    what += ": the triangle count does not match the size";
  }
  if (!solid) what += " (and it does not start with 'solid', so it is not ascii STL either)";
  throw InvalidInputError(byteMessage(path, kHeaderBytes, what));
}

void checkTolerance(const std::filesystem::path& path, double tolerance) {
  if (!(tolerance >= 0.0) || !std::isfinite(tolerance)) {
    throw InvalidInputError(
        fileMessage(path, "stlWeldTolerance must be finite and >= 0, got " + std::to_string(tolerance)));
  }
}

ReadResult readBinary(const std::filesystem::path& path, const ReadOptions& options) {
  StreamReader reader(path);
  detail::ByteProgress progress(options.progress, reader.fileSize(), "reading STL");
  unsigned char prefix[kPrefixBytes];
  reader.read(prefix, sizeof(prefix), "header");
  const std::size_t count = loadU32(prefix + kHeaderBytes);  // size already checked by detectKind
  if (count == 0) throw InvalidInputError(byteMessage(path, kHeaderBytes, "binary STL holds no triangles"));

  ReadResult result;
  result.format = MeshFormat::Stl;
  result.mesh.faces.reserve(count);
  VertexWelder welder(options.stlWeldTolerance, count / 2 + 3);
  std::vector<unsigned char> block(kBlockTriangles * kTriangleBytes);
  for (std::size_t first = 0; first < count; first += kBlockTriangles) {
    const std::size_t n = std::min(kBlockTriangles, count - first);
    reader.read(block.data(), n * kTriangleBytes, "triangles");
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned char* t = block.data() + i * kTriangleBytes;
      Face face;
      for (int c = 0; c < 3; ++c) {
        const unsigned char* q = t + 12 + 12 * c;
        const std::array<float, 3> p{loadF32(q), loadF32(q + 4), loadF32(q + 8)};
        const std::uint64_t at = kPrefixBytes + (first + i) * kTriangleBytes + 12 + 12 * c;
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
          throw InvalidInputError(byteMessage(path, at,
                                              "triangle " + std::to_string(first + i) + ": corner " +
                                                  std::to_string(c) + " has a non-finite coordinate"));
        }
        if (!welder.add(p, face[c])) {
          throw OutOfMemoryError(byteMessage(path, at, "more distinct vertices than a mesh can index"));
        }
      }
      result.mesh.faces.push_back(face);
    }
    progress.update(reader.offset());
  }
  finishMesh(welder, result);
  progress.finish();
  return result;
}

/// Whitespace-separated tokens over the lines of a text file (ascii STL does not require one
/// keyword per line).
class TokenStream {
public:
  TokenStream(StreamReader& reader, detail::ByteProgress& progress) : m_reader(reader), m_progress(progress) {}

  bool next(std::string_view& token) {
    for (;;) {
      token = nextToken(m_rest);
      if (!token.empty()) return true;
      std::string_view line;
      if (!m_reader.nextLine(line)) return false;
      m_progress.update(m_reader.offset());
      if (m_reader.lineNumber() == 1) detail::stripUtf8Bom(line);
      detail::requireTextLine(m_reader.path(), m_reader.lineNumber(), line);
      m_rest = line;
    }
  }
  /// Drops the rest of the current line (the name after solid / endsolid).
  void skipLine() { m_rest = {}; }

private:
  StreamReader& m_reader;
  detail::ByteProgress& m_progress;
  std::string_view m_rest;
};

ReadResult readAscii(const std::filesystem::path& path, const ReadOptions& options) {
  StreamReader reader(path);
  detail::ByteProgress progress(options.progress, reader.fileSize(), "reading STL");
  TokenStream tokens(reader, progress);
  const auto fail = [&reader](const std::string& what) { reader.failAtLine(what); };
  std::string_view token;
  const auto expect = [&](std::string_view keyword, std::string_view context) {
    if (!tokens.next(token)) fail("file ends " + std::string(context) + " (expected '" + std::string(keyword) + "')");
    if (!iequals(token, keyword)) {
      fail("expected '" + std::string(keyword) + "' " + std::string(context) + ", found " + quoteToken(token));
    }
  };
  const auto number = [&](std::string_view context, float& value) {
    if (!tokens.next(token)) fail("file ends inside " + std::string(context));
    if (!parseNumber(token, value)) {
      fail("malformed or out-of-range number " + quoteToken(token) + " in " + std::string(context));
    }
  };

  ReadResult result;
  result.format = MeshFormat::Stl;
  VertexWelder welder(options.stlWeldTolerance, std::size_t(reader.fileSize() / 512) + 16);
  while (tokens.next(token)) {
    if (!iequals(token, "solid")) fail("expected 'solid', found " + quoteToken(token));
    tokens.skipLine();
    for (;;) {
      if (!tokens.next(token)) fail("file ends inside a solid (missing 'endsolid')");
      if (iequals(token, "endsolid")) {
        tokens.skipLine();
        break;
      }
      if (!iequals(token, "facet")) fail("expected 'facet' or 'endsolid', found " + quoteToken(token));
      expect("normal", "after 'facet'");
      float ignored = 0.0f;
      for (int i = 0; i < 3; ++i) number("a facet normal", ignored);
      expect("outer", "before the facet's vertices");
      expect("loop", "after 'outer'");
      Face face{};
      int corners = 0;
      for (;;) {
        if (!tokens.next(token)) fail("file ends inside a facet's loop (missing 'endloop')");
        if (iequals(token, "endloop")) break;
        if (!iequals(token, "vertex")) fail("expected 'vertex' or 'endloop', found " + quoteToken(token));
        if (corners == 3) fail("facet loop has more than 3 vertices (STL facets are triangles)");
        std::array<float, 3> p{};
        for (float& c : p) number("a vertex", c);
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
          fail("non-finite vertex coordinate");
        }
        if (!welder.add(p, face[corners])) {
          throw OutOfMemoryError(
              lineMessage(path, reader.lineNumber(), "more distinct vertices than a mesh can index"));
        }
        ++corners;
      }
      if (corners != 3) {
        fail("facet loop has " + std::to_string(corners) + " vertices (STL facets are triangles, 3 vertices)");
      }
      expect("endfacet", "after 'endloop'");
      result.mesh.faces.push_back(face);
    }
  }
  if (result.mesh.faces.empty()) {
    if (reader.lineNumber() == 0) throw InvalidInputError(fileMessage(path, "file is empty"));
    fail("ascii STL holds no facets");
  }
  finishMesh(welder, result);
  progress.finish();
  return result;
}

/// Float32 positions of the mesh. \throw InvalidInputError if a position does not fit.
std::vector<std::array<float, 3>> floatPositions(const std::filesystem::path& path, const Mesh& mesh) {
  std::vector<std::array<float, 3>> out(mesh.positions.size());
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const Vec3d& p = mesh.positions[v];
    out[v] = {float(p.x), float(p.y), float(p.z)};
    if (!std::isfinite(out[v][0]) || !std::isfinite(out[v][1]) || !std::isfinite(out[v][2])) {
      throw InvalidInputError(
          fileMessage(path, "cannot write vertex " + std::to_string(v) + ": position does not fit STL's float32"));
    }
  }
  return out;
}

std::array<float, 3> faceNormalF(const Mesh& mesh, std::size_t f) {
  const Vec3d n = normalized(faceNormalVector(mesh, f));
  return {float(n.x), float(n.y), float(n.z)};
}

void writeBinary(const std::filesystem::path& path, const Mesh& mesh, const std::vector<std::array<float, 3>>& points) {
  if (mesh.faces.size() > std::numeric_limits<std::uint32_t>::max()) {
    throw InvalidInputError(fileMessage(path, "too many faces for binary STL (at most 2^32 - 1)"));
  }
  AtomicFile file(path);
  unsigned char prefix[kPrefixBytes];
  std::memset(prefix, ' ', kHeaderBytes);
  const std::string_view title = "binary STL written by unfurl";  // must not start with "solid"
  std::memcpy(prefix, title.data(), title.size());
  storeU32(prefix + kHeaderBytes, std::uint32_t(mesh.faces.size()));
  file.write(prefix, sizeof(prefix));
  std::vector<unsigned char> block(kBlockTriangles * kTriangleBytes);
  for (std::size_t first = 0; first < mesh.faces.size(); first += kBlockTriangles) {
    const std::size_t n = std::min(kBlockTriangles, mesh.faces.size() - first);
    for (std::size_t i = 0; i < n; ++i) {
      unsigned char* t = block.data() + i * kTriangleBytes;
      const std::array<float, 3> normal = faceNormalF(mesh, first + i);
      for (int k = 0; k < 3; ++k) storeF32(t + 4 * k, normal[k]);
      for (int c = 0; c < 3; ++c) {
        const std::array<float, 3>& p = points[mesh.faces[first + i][c]];
        for (int k = 0; k < 3; ++k) storeF32(t + 12 + 12 * c + 4 * k, p[k]);
      }
      t[48] = t[49] = 0;  // attribute byte count
    }
    file.write(block.data(), n * kTriangleBytes);
  }
  file.commit();
}

void writeAscii(const std::filesystem::path& path, const Mesh& mesh, const std::vector<std::array<float, 3>>& points) {
  AtomicFile file(path);
  detail::TextWriter out(file);
  const auto putTriple = [&out](const std::array<float, 3>& v) {
    for (int k = 0; k < 3; ++k) {
      out.put(' ');
      out.putNumber(v[k]);
    }
  };
  out.put("solid unfurl");
  out.endLine();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    out.put("facet normal");
    putTriple(faceNormalF(mesh, f));
    out.endLine();
    out.put("  outer loop");
    out.endLine();
    for (const std::uint32_t v : mesh.faces[f]) {
      out.put("    vertex");
      putTriple(points[v]);
      out.endLine();
    }
    out.put("  endloop");
    out.endLine();
    out.put("endfacet");
    out.endLine();
  }
  out.put("endsolid unfurl");
  out.endLine();
  out.flush();
  file.commit();
}

}  // namespace

ReadResult readStl(const std::filesystem::path& path, const ReadOptions& options) {
  checkTolerance(path, options.stlWeldTolerance);
  return detectKind(path) == StlKind::Binary ? readBinary(path, options) : readAscii(path, options);
}

void writeStl(const std::filesystem::path& path, const Mesh& mesh, bool binary) {
  mesh.validate(path.string());
  const std::vector<std::array<float, 3>> points = floatPositions(path, mesh);
  if (binary) {
    writeBinary(path, mesh, points);
  } else {
    writeAscii(path, mesh, points);
  }
}

}  // namespace unfurl::segment
