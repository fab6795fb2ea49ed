// Geomview OFF: streaming reader for the text variants [ST][C][N]OFF (vertex normals and texture
// coordinates kept, colours ignored, polygons fanned into triangles) and writer.

#include <cstdint>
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

/// x y z, normal (3), colour (up to 4), texture coordinates (2).
constexpr int kMaxVertexValues = 12;
/// A face line may end with a colour: a colour-map index or RGB(A).
constexpr std::size_t kMaxFaceColourValues = 4;
/// The shortest possible vertex line ("0 0 0\n") and triangle line ("3 0 0 0\n").
constexpr std::uint64_t kMinVertexBytes = 6;
constexpr std::uint64_t kMinFaceBytes = 8;
constexpr std::uint64_t kMaxCount = std::numeric_limits<std::uint32_t>::max();

struct OffHeader {
  bool texCoords = false;  // ST
  bool colours = false;    // C
  bool normals = false;    // N
};

class OffParser {
public:
  OffParser(const std::filesystem::path& path, const ReadOptions& options)
      : m_path(path), m_reader(path), m_progress(options.progress, m_reader.fileSize(), "reading OFF") {}

  ReadResult parse() {
    std::string_view line;
    if (!nextContent(line)) {
      if (m_reader.lineNumber() == 0) throw InvalidInputError(fileMessage(m_path, "file is empty"));
      fail("no OFF header (the file holds only comments or blank lines)");
    }
    std::string_view rest = line;
    const std::string_view keyword = nextToken(rest);
    std::uint64_t probe = 0;
    if (parseNumber(keyword, probe)) {
      rest = line;  // no header keyword: the counts come first (allowed by Geomview)
    } else {
      parseKeyword(keyword, rest);
    }
    std::string_view probeRest = rest;
    if (nextToken(probeRest).empty()) {
      if (!nextContent(line)) fail("file ends before the vertex and face counts");
      rest = line;
    }
    std::uint64_t vertexCount = 0, faceCount = 0;
    parseCounts(rest, vertexCount, faceCount);

    ReadResult result;
    result.format = MeshFormat::Off;
    result.sourceFaces = std::size_t(faceCount);
    Mesh& mesh = result.mesh;
    mesh.positions.reserve(vertexCount);
    if (m_header.normals) mesh.normals.reserve(vertexCount);
    if (m_header.texCoords) mesh.uvs.reserve(vertexCount);
    mesh.faces.reserve(faceCount);
    for (std::uint64_t v = 0; v < vertexCount; ++v) {
      if (!nextContent(line)) {
        fail("file is truncated: the header declares " + std::to_string(vertexCount) + " vertices, found " +
             std::to_string(v));
      }
      parseVertex(line, mesh);
    }
    std::vector<std::uint32_t> corners;
    for (std::uint64_t f = 0; f < faceCount; ++f) {
      if (!nextContent(line)) {
        fail("file is truncated: the header declares " + std::to_string(faceCount) + " faces, found " +
             std::to_string(f));
      }
      parseFace(line, vertexCount, corners, mesh);
    }
    if (nextContent(line)) {
      fail("unexpected data after the last face (the header declares " + std::to_string(vertexCount) +
           " vertices and " + std::to_string(faceCount) + " faces)");
    }
    m_progress.finish();
    return result;
  }

private:
  [[noreturn]] void fail(const std::string& what) const { m_reader.failAtLine(what); }

  /// Next line with content, comments ('#' to the end of the line) removed; false at end of file.
  bool nextContent(std::string_view& line) {
    while (m_reader.nextLine(line)) {
      m_progress.update(m_reader.offset());
      if (m_reader.lineNumber() == 1) detail::stripUtf8Bom(line);
      detail::requireTextLine(m_path, m_reader.lineNumber(), line);
      const std::size_t hash = line.find('#');
      if (hash != std::string_view::npos) line = line.substr(0, hash);
      std::string_view probe = line;
      if (!nextToken(probe).empty()) return true;
    }
    return false;
  }

  void parseKeyword(std::string_view keyword, std::string_view& rest) {
    std::string_view k = keyword;
    const auto take = [&k](std::string_view prefix) {
      if (k.substr(0, prefix.size()) != prefix) return false;
      k.remove_prefix(prefix.size());
      return true;
    };
    m_header.texCoords = take("ST");
    m_header.colours = take("C");
    m_header.normals = take("N");
    const bool fourD = take("4");
    const bool nDim = take("n");
    if (k != "OFF") {
      fail("not an OFF file: expected a header such as OFF, COFF, NOFF or STOFF, found " + quoteToken(keyword));
    }
    if (fourD || nDim) {
      fail("unsupported OFF variant " + quoteToken(keyword) + ": only 3D vertices are supported (no 4OFF / nOFF)");
    }
    std::string_view probe = rest;
    if (nextToken(probe) == "BINARY") fail("binary OFF is not supported (convert it to text OFF, PLY or OBJ)");
  }

  void parseCounts(std::string_view rest, std::uint64_t& vertexCount, std::uint64_t& faceCount) {
    std::uint64_t counts[3] = {0, 0, 0};
    int n = 0;
    for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
      if (n == 3) fail("too many values on the counts line (expected: vertices faces [edges])");
      if (!parseNumber(token, counts[n]))
        fail("malformed count " + quoteToken(token) + " (expected: vertices faces edges)");
      ++n;
    }
    if (n < 2) fail("the counts line needs the number of vertices and faces");
    vertexCount = counts[0];
    faceCount = counts[1];
    if (vertexCount == 0) fail("the header declares no vertices");
    if (faceCount == 0) fail("the header declares no faces");
    // Checked before anything is allocated: every element needs a few bytes of the file (a
    // count beyond the bytes that follow is a truncated file or a lying header, not a big mesh).
    const std::uint64_t remaining = m_reader.remaining();
    const bool truncated = vertexCount > remaining || faceCount > remaining ||
                           vertexCount * kMinVertexBytes + faceCount * kMinFaceBytes > remaining + 1;
    if (truncated) {
      fail("file is truncated: the header declares " + std::to_string(vertexCount) + " vertices and " +
           std::to_string(faceCount) + " faces (at least " + std::to_string(kMinVertexBytes) + " and " +
           std::to_string(kMinFaceBytes) + " bytes each), but only " + std::to_string(remaining) + " bytes follow");
    }
    if (vertexCount > kMaxCount || faceCount > kMaxCount) {
      throw OutOfMemoryError(lineMessage(m_path, m_reader.lineNumber(),
                                         "the header declares " + std::to_string(vertexCount) + " vertices and " +
                                             std::to_string(faceCount) + " faces; at most " +
                                             std::to_string(kMaxCount) + " of each are supported"));
    }
  }

  void parseVertex(std::string_view rest, Mesh& mesh) {
    double values[kMaxVertexValues];
    int count = 0;
    for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
      if (count == kMaxVertexValues) {
        fail("too many values for a vertex (at most " + std::to_string(kMaxVertexValues) + ")");
      }
      if (!parseNumber(token, values[count])) fail("malformed number " + quoteToken(token) + " in vertex");
      ++count;
    }
    const int normalValues = m_header.normals ? 3 : 0;
    const int uvValues = m_header.texCoords ? 2 : 0;
    const int needed = 3 + normalValues + uvValues;
    if (count < needed) {
      fail("vertex needs " + std::to_string(needed) + " values (x y z" + (normalValues ? " nx ny nz" : "") +
           (uvValues ? " s t" : "") + "), found " + std::to_string(count));
    }
    for (int i = 0; i < 3 + normalValues; ++i) {
      if (!std::isfinite(values[i])) fail(i < 3 ? "non-finite vertex coordinate" : "non-finite vertex normal");
    }
    mesh.positions.push_back({values[0], values[1], values[2]});
    if (m_header.normals) mesh.normals.push_back(detail::unitNormal({values[3], values[4], values[5]}));
    if (m_header.texCoords) {
      // Texture coordinates come last, after the colour (whose size, 3 or 4, varies).
      const int at = m_header.colours ? count - 2 : 3 + normalValues;
      if (!std::isfinite(values[at]) || !std::isfinite(values[at + 1])) fail("non-finite texture coordinate");
      mesh.uvs.push_back({values[at], values[at + 1]});
    }
  }

  void parseFace(std::string_view rest, std::uint64_t vertexCount, std::vector<std::uint32_t>& corners, Mesh& mesh) {
    const std::string_view first = nextToken(rest);
    std::uint64_t n = 0;
    if (!parseNumber(first, n)) fail("malformed corner count " + quoteToken(first) + " at the start of a face");
    if (n < 3) fail("face needs at least 3 corners, found " + std::to_string(n));
    corners.clear();
    for (std::string_view token = nextToken(rest); !token.empty() && corners.size() < n; token = nextToken(rest)) {
      std::int64_t index = 0;
      if (!parseNumber(token, index)) fail("malformed vertex index " + quoteToken(token) + " in face");
      if (index < 0 || std::uint64_t(index) >= vertexCount) {
        fail("face references vertex " + std::to_string(index) + ", but the file has " + std::to_string(vertexCount) +
             " vertices");
      }
      corners.push_back(std::uint32_t(index));
      if (corners.size() == n) break;
    }
    if (corners.size() < n) {
      fail("face declares " + std::to_string(n) + " corners but lists " + std::to_string(corners.size()));
    }
    std::size_t colourValues = 0;
    for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
      double value = 0.0;
      if (!parseNumber(token, value)) fail("malformed colour value " + quoteToken(token) + " after a face");
      if (++colourValues > kMaxFaceColourValues) {
        fail("too many values for a face with " + std::to_string(n) + " corners (at most " +
             std::to_string(kMaxFaceColourValues) + " colour values may follow the indices)");
      }
    }
    for (std::size_t i = 1; i + 1 < corners.size(); ++i) mesh.faces.push_back({corners[0], corners[i], corners[i + 1]});
  }

  const std::filesystem::path& m_path;
  StreamReader m_reader;
  detail::ByteProgress m_progress;
  OffHeader m_header;
};

}  // namespace

ReadResult readOff(const std::filesystem::path& path, const ReadOptions& options) {
  OffParser parser(path, options);
  return parser.parse();
}

void writeOff(const std::filesystem::path& path, const Mesh& mesh) {
  const bool normals = mesh.hasNormals();
  const bool uvs = mesh.hasUvs();
  detail::requireWritableMesh(path, mesh, normals, uvs);
  AtomicFile file(path);
  detail::TextWriter out(file);
  out.put(uvs ? "ST" : "");
  out.put(normals ? "NOFF" : "OFF");
  out.endLine();
  out.putNumber(std::uint64_t(mesh.positions.size()));
  out.put(' ');
  out.putNumber(std::uint64_t(mesh.faces.size()));
  out.put(" 0");
  out.endLine();
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const Vec3d& p = mesh.positions[v];
    out.putNumber(p.x);
    out.put(' ');
    out.putNumber(p.y);
    out.put(' ');
    out.putNumber(p.z);
    if (normals) {
      const Vec3d& n = mesh.normals[v];
      out.put(' ');
      out.putNumber(n.x);
      out.put(' ');
      out.putNumber(n.y);
      out.put(' ');
      out.putNumber(n.z);
    }
    if (uvs) {
      out.put(' ');
      out.putNumber(mesh.uvs[v].x);
      out.put(' ');
      out.putNumber(mesh.uvs[v].y);
    }
    out.endLine();
  }
  for (const Face& f : mesh.faces) {
    out.put('3');
    for (const std::uint32_t v : f) {
      out.put(' ');
      out.putNumber(std::uint64_t(v));
    }
    out.endLine();
  }
  out.flush();
  file.commit();
}

}  // namespace unfurl::segment
