// Wavefront OBJ: streaming reader (v / vt / vn / f with every index form, negative indices,
// polygons fanned into triangles) and writer (v / vt / vn / f, optional MTL with a texture).

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "mesh_io_common.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::segment {
namespace {

constexpr std::uint32_t kNoIndex = std::numeric_limits<std::uint32_t>::max();
/// Largest 0-based index a Face can hold (kNoIndex is reserved).
constexpr std::uint64_t kMaxIndex = std::uint64_t(kNoIndex) - 1;

enum class Element : int { Vertex = 0, TexCoord = 1, Normal = 2 };

const char* elementName(Element element) {
  switch (element) {
    case Element::Vertex: return "vertex";
    case Element::TexCoord: return "texture coordinate";
    case Element::Normal: return "normal";
  }
  return "element";
}

const char* elementPlural(Element element) {
  switch (element) {
    case Element::Vertex: return "vertices";
    case Element::TexCoord: return "texture coordinates";
    case Element::Normal: return "normals";
  }
  return "elements";
}

/// A face that referenced an element not defined yet (OBJ allows forward references); checked
/// against the final counts at the end of the file.
struct ForwardReference {
  std::size_t line;
  Element element;
  std::uint64_t index;  // 0-based, the largest such index of this element on the line
};

/// Tracks which vt (or vn) each vertex is used with. The attribute becomes per-vertex only when
/// every face corner carries one and each vertex always gets the same value; vertices are never
/// split.
template <typename T>
class CornerAttribute {
public:
  /// Corner of vertex `v` carries attribute `a` (kNoIndex: none). `vertexCount` and `values` are
  /// what the file has defined so far; references beyond them are checked at the end.
  void use(std::uint32_t v, std::uint32_t a, std::size_t line, std::size_t vertexCount, const std::vector<T>& values) {
    if (a == kNoIndex) {
      if (m_cornersWithout++ == 0) m_firstWithoutLine = line;
      return;
    }
    ++m_cornersWith;
    if (m_conflict || m_cornersWithout > 0) return;  // dropped anyway
    if (v >= vertexCount || a >= values.size()) {
      m_deferred.push_back({v, a, line});
      return;
    }
    bind(v, a, line, vertexCount, values);
  }

  /// Resolves the deferred bindings; call once all elements are known (and range-checked).
  void finish(std::size_t vertexCount, const std::vector<T>& values) {
    for (const Deferred& d : m_deferred) {
      if (m_conflict) break;
      bind(d.vertex, d.attribute, d.line, vertexCount, values);
    }
    m_deferred.clear();
  }

  bool present() const noexcept { return m_cornersWith > 0; }
  bool usable() const noexcept { return m_cornersWith > 0 && m_cornersWithout == 0 && !m_conflict; }

  /// Why the attribute was dropped (only when present() && !usable()).
  std::string dropReason(const char* plural) const {
    if (m_cornersWithout > 0) {
      return "dropped " + std::string(plural) + ": " + std::to_string(m_cornersWithout) +
             " face corners have none (first on line " + std::to_string(m_firstWithoutLine) + ")";
    }
    return "dropped " + std::string(plural) + ": vertex " + std::to_string(m_conflictVertex + 1) +
           " is used with different values (line " + std::to_string(m_conflictLine) + "); vertices are not split";
  }

  /// Attribute index bound to vertex v, or kNoIndex (unreferenced vertex).
  std::uint32_t boundTo(std::size_t v) const noexcept { return v < m_binding.size() ? m_binding[v] : kNoIndex; }

private:
  struct Deferred {
    std::uint32_t vertex;
    std::uint32_t attribute;
    std::size_t line;
  };

  void bind(std::uint32_t v, std::uint32_t a, std::size_t line, std::size_t vertexCount, const std::vector<T>& values) {
    if (v >= m_binding.size()) m_binding.resize(std::max<std::size_t>(vertexCount, std::size_t(v) + 1), kNoIndex);
    std::uint32_t& bound = m_binding[v];
    if (bound == kNoIndex) {
      bound = a;
    } else if (bound != a && !(values[bound] == values[a])) {
      m_conflict = true;
      m_conflictVertex = v;
      m_conflictLine = line;
    }
  }

  std::vector<std::uint32_t> m_binding;
  std::vector<Deferred> m_deferred;
  std::size_t m_cornersWith = 0;
  std::size_t m_cornersWithout = 0;
  std::size_t m_firstWithoutLine = 0;
  bool m_conflict = false;
  std::uint32_t m_conflictVertex = 0;
  std::size_t m_conflictLine = 0;
};

class ObjParser {
public:
  explicit ObjParser(const std::filesystem::path& path) : m_path(path) {}

  void parseLine(std::string_view line, std::size_t lineNumber) {
    m_line = lineNumber;
    detail::requireTextLine(m_path, lineNumber, line);
    std::string_view rest = line;
    const std::string_view key = nextToken(rest);
    if (key.empty() || key.front() == '#') return;
    if (key == "v") {
      parseVertex(rest);
    } else if (key == "f" || key == "fo") {
      parseFace(rest);
    } else if (key == "vt") {
      parseTexCoord(rest);
    } else if (key == "vn") {
      parseNormal(rest);
    } else if (!isKnownIgnoredKeyword(key)) {
      if (m_unknownLines++ == 0) {
        m_firstUnknown = std::string(key.substr(0, 40));
        m_firstUnknownLine = lineNumber;
      }
    }
  }

  ReadResult finish(std::size_t lastLine) {
    m_line = lastLine;
    if (m_faces.empty()) {
      if (lastLine == 0) throw InvalidInputError(fileMessage(m_path, "file is empty"));
      fail("end of file without any face (" + std::to_string(m_positions.size()) + " vertices read)");
    }
    const std::size_t counts[3] = {m_positions.size(), m_texCoords.size(), m_normals.size()};
    for (const ForwardReference& ref : m_forward) {
      const std::size_t have = counts[int(ref.element)];
      if (ref.index >= have) {
        throw InvalidInputError(lineMessage(m_path, ref.line,
                                            "face references " + std::string(elementName(ref.element)) + " " +
                                                std::to_string(ref.index + 1) + ", but the file has " +
                                                std::to_string(have) + " " + elementPlural(ref.element)));
      }
    }
    m_uvBinding.finish(m_positions.size(), m_texCoords);
    m_normalBinding.finish(m_positions.size(), m_normals);

    ReadResult result;
    result.format = MeshFormat::Obj;
    result.sourceFaces = m_polygons;
    const std::size_t n = m_positions.size();
    if (m_uvBinding.usable()) {
      result.mesh.uvs.resize(n);
      for (std::size_t v = 0; v < n; ++v) {
        const std::uint32_t t = m_uvBinding.boundTo(v);
        if (t != kNoIndex) result.mesh.uvs[v] = m_texCoords[t];
      }
    } else if (m_uvBinding.present()) {
      result.warnings.push_back(m_uvBinding.dropReason("texture coordinates"));
    }
    if (m_normalBinding.usable()) {
      result.mesh.normals.resize(n);
      for (std::size_t v = 0; v < n; ++v) {
        const std::uint32_t t = m_normalBinding.boundTo(v);
        if (t != kNoIndex) result.mesh.normals[v] = detail::unitNormal(m_normals[t]);
      }
    } else if (m_normalBinding.present()) {
      result.warnings.push_back(m_normalBinding.dropReason("normals"));
    }
    if (m_unknownLines > 0) {
      result.warnings.push_back("ignored " + std::to_string(m_unknownLines) +
                                " lines with unsupported keywords (first: " + quoteToken(m_firstUnknown) + " on line " +
                                std::to_string(m_firstUnknownLine) + ")");
    }
    result.mesh.positions = std::move(m_positions);
    result.mesh.faces = std::move(m_faces);
    return result;
  }

private:
  [[noreturn]] void fail(const std::string& what) const { throw InvalidInputError(lineMessage(m_path, m_line, what)); }

  static bool isKnownIgnoredKeyword(std::string_view key) {
    static constexpr std::string_view kIgnored[] = {
        "mtllib", "usemtl", "o",          "g",         "s",     "l",     "p",        "vp",       "cstype",
        "deg",    "bmat",   "step",       "curv",      "curv2", "surf",  "parm",     "trim",     "hole",
        "scrv",   "sp",     "end",        "con",       "mg",    "bevel", "c_interp", "d_interp", "lod",
        "usemap", "maplib", "shadow_obj", "trace_obj", "ctech", "stech", "call",     "csh"};
    return std::find(std::begin(kIgnored), std::end(kIgnored), key) != std::end(kIgnored);
  }

  /// Parses up to `maxValues` numbers (the rest of the line, up to a comment); returns the count.
  int parseNumbers(std::string_view rest, double* values, int maxValues, const char* what) const {
    int count = 0;
    for (;;) {
      const std::string_view token = nextToken(rest);
      if (token.empty() || token.front() == '#') break;
      if (count == maxValues) {
        fail("too many values for a " + std::string(what) + " (at most " + std::to_string(maxValues) + ")");
      }
      if (!parseNumber(token, values[count])) {
        fail("malformed number " + quoteToken(token) + " in " + std::string(what));
      }
      ++count;
    }
    return count;
  }

  void requireFinite(const double* values, int count, const char* what) const {
    for (int i = 0; i < count; ++i) {
      if (!std::isfinite(values[i])) fail("non-finite " + std::string(what) + " coordinate");
    }
  }

  void parseVertex(std::string_view rest) {
    // x y z [w], or x y z r g b [a] / x y z w r g b (vertex colours are ignored, as is w).
    double values[7];
    const int count = parseNumbers(rest, values, 7, "vertex");
    if (count < 3) fail("vertex needs 3 coordinates, found " + std::to_string(count));
    requireFinite(values, 3, "vertex");
    if (m_positions.size() > kMaxIndex) fail("more vertices than a mesh can index");
    m_positions.push_back({values[0], values[1], values[2]});
  }

  void parseTexCoord(std::string_view rest) {
    double values[3] = {0.0, 0.0, 0.0};
    const int count = parseNumbers(rest, values, 3, "texture coordinate");
    if (count < 1) fail("texture coordinate needs at least 1 value");
    requireFinite(values, count, "texture");
    m_texCoords.push_back({values[0], values[1]});
  }

  void parseNormal(std::string_view rest) {
    double values[3];
    const int count = parseNumbers(rest, values, 3, "normal");
    if (count != 3) fail("normal needs 3 values, found " + std::to_string(count));
    requireFinite(values, 3, "normal");
    m_normals.push_back({values[0], values[1], values[2]});
  }

  /// 0-based index of `raw` (1-based, or negative = relative to the `count` elements so far).
  std::uint32_t resolve(std::int64_t raw, std::size_t count, Element element, std::int64_t& maxForward) const {
    if (raw > 0) {
      const auto index = std::uint64_t(raw) - 1;
      if (index > kMaxIndex)
        fail(std::string(elementName(element)) + " index " + std::to_string(raw) + " is too large");
      if (index >= count) maxForward = std::max(maxForward, std::int64_t(index));
      return std::uint32_t(index);
    }
    if (raw == 0) fail(std::string(elementName(element)) + " index 0 in face (OBJ indices start at 1)");
    if (raw < -std::int64_t(count)) {
      fail("relative " + std::string(elementName(element)) + " index " + std::to_string(raw) +
           " reaches before the first " + elementName(element) + ": only " + std::to_string(count) + " " +
           elementPlural(element) + " are defined before this line");
    }
    return std::uint32_t(std::int64_t(count) + raw);
  }

  static bool parseInt(const char*& p, const char* end, std::int64_t& value) {
    const auto result = std::from_chars(p, end, value);
    if (result.ec != std::errc()) return false;
    p = result.ptr;
    return true;
  }

  void parseFace(std::string_view rest) {
    m_corners.clear();
    std::int64_t maxForward[3] = {-1, -1, -1};
    for (;;) {
      const std::string_view token = nextToken(rest);
      if (token.empty() || token.front() == '#') break;
      const char* p = token.data();
      const char* end = p + token.size();
      std::int64_t rawV = 0, rawT = 0, rawN = 0;
      bool hasT = false, hasN = false;
      bool ok = parseInt(p, end, rawV);
      if (ok && p != end) {
        ok = *p++ == '/';
        if (ok && p != end && *p != '/') {
          ok = parseInt(p, end, rawT);
          hasT = ok;
        }
        if (ok && p != end) {
          ok = *p++ == '/' && parseInt(p, end, rawN);
          hasN = ok;
        }
        ok = ok && (hasT || hasN) && p == end;
      }
      if (!ok) fail("malformed face corner " + quoteToken(token) + " (expected v, v/vt, v//vn or v/vt/vn)");
      Corner corner;
      corner.v = resolve(rawV, m_positions.size(), Element::Vertex, maxForward[0]);
      corner.t = hasT ? resolve(rawT, m_texCoords.size(), Element::TexCoord, maxForward[1]) : kNoIndex;
      corner.n = hasN ? resolve(rawN, m_normals.size(), Element::Normal, maxForward[2]) : kNoIndex;
      m_corners.push_back(corner);
    }
    if (m_corners.size() < 3) {
      fail("face needs at least 3 corners, found " + std::to_string(m_corners.size()));
    }
    for (int e = 0; e < 3; ++e) {
      if (maxForward[e] >= 0) m_forward.push_back({m_line, Element(e), std::uint64_t(maxForward[e])});
    }
    for (const Corner& c : m_corners) {
      m_uvBinding.use(c.v, c.t, m_line, m_positions.size(), m_texCoords);
      m_normalBinding.use(c.v, c.n, m_line, m_positions.size(), m_normals);
    }
    ++m_polygons;
    for (std::size_t i = 1; i + 1 < m_corners.size(); ++i) {
      m_faces.push_back({m_corners[0].v, m_corners[i].v, m_corners[i + 1].v});
    }
  }

  struct Corner {
    std::uint32_t v, t, n;
  };
  std::size_t m_polygons = 0;

  const std::filesystem::path& m_path;
  std::size_t m_line = 0;
  std::vector<Vec3d> m_positions;
  std::vector<Vec2d> m_texCoords;
  std::vector<Vec3d> m_normals;
  std::vector<Face> m_faces;
  std::vector<Corner> m_corners;
  std::vector<ForwardReference> m_forward;
  CornerAttribute<Vec2d> m_uvBinding;
  CornerAttribute<Vec3d> m_normalBinding;
  std::size_t m_unknownLines = 0;
  std::string m_firstUnknown;
  std::size_t m_firstUnknownLine = 0;
};

std::string mtlText(const std::string& material, const std::string& textureFile) {
  return "# written by unfurl\nnewmtl " + material + "\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd " +
         textureFile + "\n";
}

bool isCommentLine(std::string_view line) {
  const std::size_t first = line.find_first_not_of(" \t");
  return first != std::string_view::npos && line[first] == '#';
}

}  // namespace

ReadResult readObj(const std::filesystem::path& path, const ReadOptions& options) {
  StreamReader reader(path);
  detail::ByteProgress progress(options.progress, reader.fileSize(), "reading OBJ");
  ObjParser parser(path);
  std::string joined;  // a logical line continued with '\' over several physical lines
  std::size_t joinedStart = 0;
  std::string_view line;
  bool first = true;
  while (reader.nextLine(line)) {
    progress.update(reader.offset());
    if (first) {
      detail::stripUtf8Bom(line);
      first = false;
    }
    // A backslash at the end continues the line, except in a comment ("# C:\models\" ends there).
    const bool continued = !line.empty() && line.back() == '\\' && !isCommentLine(line);
    if (continued || !joined.empty()) {
      if (joined.empty()) joinedStart = reader.lineNumber();
      joined.append(line.substr(0, continued ? line.size() - 1 : line.size()));
      joined.push_back(' ');
      if (continued) continue;
      parser.parseLine(joined, joinedStart);
      joined.clear();
      continue;
    }
    parser.parseLine(line, reader.lineNumber());
  }
  if (!joined.empty()) parser.parseLine(joined, joinedStart);
  ReadResult result = parser.finish(reader.lineNumber());
  progress.finish();
  return result;
}

void writeObj(const std::filesystem::path& path, const Mesh& mesh, const ObjWriteOptions& options) {
  const bool uvs = options.writeUvs && mesh.hasUvs();
  const bool normals = options.writeNormals && mesh.hasNormals();
  detail::requireWritableMesh(path, mesh, normals, uvs);

  AtomicFile file(path);
  detail::TextWriter out(file);
  for (const std::string& comment : options.headerComments) {
    // One "# " line per line of the comment, so a newline in a comment cannot end it.
    std::string_view rest = comment;
    do {
      const std::size_t nl = rest.find('\n');
      std::string_view part = rest.substr(0, nl);
      if (!part.empty() && part.back() == '\r') part.remove_suffix(1);
      out.put(part.empty() ? "#" : "# ");
      out.put(part);
      out.endLine();
      rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
    } while (!rest.empty());
  }

  const std::string material = "unfurl_texture";
  std::filesystem::path mtlPath;
  if (!options.textureFile.empty()) {
    mtlPath = path.parent_path() / (path.stem().string() + ".mtl");
    out.put("mtllib ");
    out.put(mtlPath.filename().string());
    out.endLine();
  }
  for (const Vec3d& p : mesh.positions) {
    out.put("v ");
    out.putNumber(p.x);
    out.put(' ');
    out.putNumber(p.y);
    out.put(' ');
    out.putNumber(p.z);
    out.endLine();
  }
  if (uvs) {
    for (const Vec2d& t : mesh.uvs) {
      out.put("vt ");
      out.putNumber(t.x);
      out.put(' ');
      out.putNumber(t.y);
      out.endLine();
    }
  }
  if (normals) {
    for (const Vec3d& n : mesh.normals) {
      out.put("vn ");
      out.putNumber(n.x);
      out.put(' ');
      out.putNumber(n.y);
      out.put(' ');
      out.putNumber(n.z);
      out.endLine();
    }
  }
  if (!mtlPath.empty()) {
    out.put("usemtl ");
    out.put(material);
    out.endLine();
  }
  for (const Face& f : mesh.faces) {
    out.put('f');
    for (const std::uint32_t v : f) {
      const std::uint64_t index = std::uint64_t(v) + 1;
      out.put(' ');
      out.putNumber(index);
      if (uvs || normals) {
        out.put('/');
        if (uvs) out.putNumber(index);
        if (normals) {
          out.put('/');
          out.putNumber(index);
        }
      }
    }
    out.endLine();
  }
  out.flush();

  if (!mtlPath.empty()) {
    AtomicFile mtl(mtlPath);
    mtl.write(mtlText(material, options.textureFile));
    mtl.commit();
  }
  file.commit();
}

}  // namespace unfurl::segment
