#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "mesh_io_fixtures.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::segment {
namespace {

using test::errorOf;

using test::TempDir;
using test::writeFile;

/// Reads the PLY text `contents` from a fresh file and returns the error message.
std::string plyError(const std::string& contents, const std::string& name = "bad.ply",
                     Status status = Status::InvalidInput) {
  TempDir dir;
  writeFile(dir / name, contents);
  const std::string message = errorOf([&] { readPly(dir / name); }, status);
  EXPECT_NE(message.find(name), std::string::npos) << "message does not name the file: " << message;
  return message;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

/// Builds binary bodies by hand, in either byte order.
class Bytes {
public:
  explicit Bytes(bool bigEndian) : m_big(bigEndian) {}
  template <typename T>
  Bytes& put(T value) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &value, sizeof(T));
    if (m_big) std::reverse(b, b + sizeof(T));  // the test host is little endian (x86-64)
    m_data.append(reinterpret_cast<const char*>(b), sizeof(T));
    return *this;
  }
  Bytes& text(const std::string& s) {
    m_data += s;
    return *this;
  }
  const std::string& str() const { return m_data; }

private:
  bool m_big;
  std::string m_data;
};

/// Two triangles over four vertices, with normals and uvs that are not exact in float.
Mesh makeSquare(bool normals, bool uvs) {
  Mesh mesh;
  mesh.positions = {{0.1, 0.2, 0.3}, {1.0 / 3.0, -2.5e-7, 7.0}, {1e10 + 0.5, 2.0, -3.0}, {-0.0, 5.0, 1.0 / 7.0}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  if (normals) mesh.normals = {{0, 0, 1}, {0.6, 0.8, 0}, {1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0}, {0, -1, 0}};
  if (uvs) mesh.uvs = {{0.0, 0.0}, {0.1, 0.0}, {1.0 / 9.0, 0.7}, {0.0, 1e-300}};
  return mesh;
}

void expectSameMesh(const Mesh& a, const Mesh& b) {
  ASSERT_EQ(a.positions.size(), b.positions.size());
  ASSERT_EQ(a.faces.size(), b.faces.size());
  ASSERT_EQ(a.normals.size(), b.normals.size());
  ASSERT_EQ(a.uvs.size(), b.uvs.size());
  for (std::size_t i = 0; i < a.positions.size(); ++i) EXPECT_EQ(a.positions[i], b.positions[i]) << "vertex " << i;
  for (std::size_t i = 0; i < a.normals.size(); ++i) EXPECT_EQ(a.normals[i], b.normals[i]) << "normal " << i;
  for (std::size_t i = 0; i < a.uvs.size(); ++i) EXPECT_EQ(a.uvs[i], b.uvs[i]) << "uv " << i;
  for (std::size_t i = 0; i < a.faces.size(); ++i) EXPECT_EQ(a.faces[i], b.faces[i]) << "face " << i;
}

Vec3d toFloat(Vec3d p) { return {double(float(p.x)), double(float(p.y)), double(float(p.z))}; }
Vec2d toFloat(Vec2d p) { return {double(float(p.x)), double(float(p.y))}; }

Mesh floatCopy(const Mesh& mesh) {
  Mesh out = mesh;
  for (auto& p : out.positions) p = toFloat(p);
  for (auto& n : out.normals) n = toFloat(n);
  for (auto& uv : out.uvs) uv = toFloat(uv);
  return out;
}

const PlyEncoding kEncodings[] = {PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian, PlyEncoding::Ascii};

// --- round trips ---------------------------------------------------------------------------------------

TEST(PlyWriter, RoundTripsDoublesExactlyInAllEncodings) {
  TempDir dir;
  const Mesh mesh = makeSquare(true, true);
  for (const PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(int(encoding));
    writePly(dir / "m.ply", mesh, {encoding, true});
    const ReadResult r = readPly(dir / "m.ply");
    EXPECT_EQ(r.format, MeshFormat::Ply);
    EXPECT_TRUE(r.warnings.empty());
    expectSameMesh(r.mesh, mesh);
  }
}

TEST(PlyWriter, RoundTripsFloatsAsTheirFloatValuesInAllEncodings) {
  TempDir dir;
  const Mesh mesh = makeSquare(true, true);
  const Mesh expected = floatCopy(mesh);
  for (const PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(int(encoding));
    writePly(dir / "m.ply", mesh, {encoding, false});
    expectSameMesh(readPly(dir / "m.ply").mesh, expected);
  }
}

TEST(PlyWriter, RoundTripsWithoutNormalsOrUvs) {
  TempDir dir;
  for (const bool normals : {false, true}) {
    for (const bool uvs : {false, true}) {
      const Mesh mesh = makeSquare(normals, uvs);
      for (const PlyEncoding encoding : kEncodings) {
        SCOPED_TRACE(std::to_string(normals) + std::to_string(uvs) + std::to_string(int(encoding)));
        writePly(dir / "m.ply", mesh, {encoding, true});
        const Mesh back = readPly(dir / "m.ply").mesh;
        EXPECT_EQ(back.hasNormals(), normals);
        EXPECT_EQ(back.hasUvs(), uvs);
        expectSameMesh(back, mesh);
      }
    }
  }
}

TEST(PlyWriter, RoundTripsALargerGrid) {
  TempDir dir;
  Mesh mesh = test::makeGrid(40, 30, 0.37);
  for (auto& p : mesh.positions) p.z = std::sin(p.x) * std::cos(p.y);
  for (const PlyEncoding encoding : kEncodings) {
    writePly(dir / "g.ply", mesh, {encoding, true});
    expectSameMesh(readPly(dir / "g.ply").mesh, mesh);
  }
}

TEST(PlyWriter, WritesTheDocumentedHeader) {
  TempDir dir;
  writePly(dir / "le.ply", makeSquare(true, true));
  const std::string le = test::readFile(dir / "le.ply");
  EXPECT_EQ(le.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  for (const char* line : {"element vertex 4\n", "property double x\n", "property double nz\n", "property double u\n",
                           "property double v\n", "element face 2\n", "property list uchar int vertex_indices\n"}) {
    EXPECT_TRUE(contains(le, line)) << line;
  }
  writePly(dir / "be.ply", makeSquare(false, false), {PlyEncoding::BinaryBigEndian, false});
  const std::string be = test::readFile(dir / "be.ply");
  EXPECT_TRUE(contains(be, "format binary_big_endian 1.0\n"));
  EXPECT_TRUE(contains(be, "property float y\n"));
  EXPECT_FALSE(contains(be, "nx"));
  // Binary body size: 4 vertices × 3 floats + 2 faces × (1 + 3 × 4) bytes.
  const std::size_t body = be.size() - (be.find("end_header\n") + 11);
  EXPECT_EQ(body, 4u * 12u + 2u * 13u);
  // The first big-endian float is x of vertex 0 (0.1f).
  const std::size_t start = be.find("end_header\n") + 11;
  unsigned char b[4];
  for (int i = 0; i < 4; ++i) b[i] = static_cast<unsigned char>(be[start + 3 - i]);
  float x = 0;
  std::memcpy(&x, b, 4);
  EXPECT_EQ(x, 0.1f);

  writePly(dir / "a.ply", makeSquare(false, false), {PlyEncoding::Ascii, true});
  const std::string a = test::readFile(dir / "a.ply");
  EXPECT_TRUE(contains(a, "format ascii 1.0\n"));
  EXPECT_TRUE(contains(a, "\n0.1 0.2 0.3\n"));
  EXPECT_TRUE(contains(a, "\n3 0 1 2\n3 0 2 3\n"));
}

TEST(PlyWriter, RejectsInvalidMeshesAndMissingFolders) {
  TempDir dir;
  Mesh bad = makeSquare(false, false);
  bad.faces.push_back({0, 1, 9});
  EXPECT_TRUE(contains(errorOf([&] { writePly(dir / "bad.ply", bad); }), "face 2"));
  Mesh nan = makeSquare(false, false);
  nan.positions[2].y = NAN;
  EXPECT_TRUE(contains(errorOf([&] { writePly(dir / "nan.ply", nan); }), "vertex 2"));
  Mesh huge = makeSquare(false, false);
  huge.positions[1].x = 1e300;
  EXPECT_NO_THROW(writePly(dir / "huge.ply", huge));
  EXPECT_TRUE(contains(errorOf([&] { writePly(dir / "huge32.ply", huge, {PlyEncoding::Ascii, false}); }), "float"));
  errorOf([&] { writePly(dir / "no" / "such" / "x.ply", makeSquare(false, false)); }, Status::Io);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.ply"));
  EXPECT_FALSE(std::filesystem::exists(dir / "huge32.ply"));
}

// --- reading what others write ----------------------------------------------------------------------------

TEST(PlyReader, ReadsAsciiWithCommentsObjInfoAndExtraWhitespace) {
  TempDir dir;
  writeFile(dir / "a.ply",
            "ply\r\n"
            "format ascii 1.0\r\n"
            "comment made by hand\r\n"
            "obj_info anything goes here\r\n"
            "element vertex 3\r\n"
            "property float x\r\n"
            "property float y\r\n"
            "property float z\r\n"
            "element face 1\r\n"
            "property list uchar int vertex_indices\r\n"
            "end_header\r\n"
            "  0 0   0  \r\n"
            "\t1 0 0\r\n"
            "\r\n"
            "0 1 0.5\r\n"
            "3  0 1 2   \r\n"
            "\r\n");
  const ReadResult r = readPly(dir / "a.ply");
  ASSERT_EQ(r.mesh.vertexCount(), 3u);
  ASSERT_EQ(r.mesh.faceCount(), 1u);
  EXPECT_EQ(r.mesh.positions[2], (Vec3d{0, 1, 0.5}));
  EXPECT_EQ(r.mesh.faces[0], (Face{0, 1, 2}));
  EXPECT_FALSE(r.mesh.hasNormals());
  EXPECT_FALSE(r.mesh.hasUvs());
}

TEST(PlyReader, FanTriangulatesPolygons) {
  TempDir dir;
  writeFile(dir / "p.ply",
            "ply\nformat ascii 1.0\nelement vertex 6\nproperty double x\nproperty double y\nproperty double z\n"
            "element face 2\nproperty list uchar uint vertex_index\nend_header\n"
            "0 0 0\n1 0 0\n2 1 0\n1 2 0\n0 2 0\n-1 1 0\n"
            "4 0 1 2 3\n5 0 1 3 4 5\n");
  const Mesh m = readPly(dir / "p.ply").mesh;
  const std::vector<Face> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 3}, {0, 3, 4}, {0, 4, 5}};
  EXPECT_EQ(m.faces, expected);
}

TEST(PlyReader, SkipsUnknownPropertiesAndElementsInAscii) {
  TempDir dir;
  writeFile(dir / "s.ply",
            "ply\nformat ascii 1.0\n"
            "element material 2\nproperty uchar red\nproperty list uchar float weights\n"
            "element vertex 3\n"
            "property uchar red\nproperty float confidence\nproperty float x\nproperty list int short tags\n"
            "property float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
            "property float s\nproperty float t\nproperty double quality\n"
            "element face 1\n"
            "property uchar flags\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n"
            "property uchar green\n"
            "element edge 2\nproperty int vertex1\nproperty int vertex2\n"
            "end_header\n"
            "255 2 0.5 0.25\n"
            "0 0\n"
            "10 0.5 1 2 7 -3 2 3 0 0 1 0.25 0.75 9.5\n"
            "11 0.5 4 0 5 6 0 1 0 0.5 0.5 9.5\n"
            "12 0.5 7 3 1 2 3 8 9 1 0 0 1 1 9.5\n"
            "1 3 0 1 2 6 0 0 1 0 0 1 200\n"
            "0 1\n1 2\n");
  const ReadResult r = readPly(dir / "s.ply");
  ASSERT_EQ(r.mesh.vertexCount(), 3u);
  EXPECT_EQ(r.mesh.positions[0], (Vec3d{1, 2, 3}));
  EXPECT_EQ(r.mesh.positions[1], (Vec3d{4, 5, 6}));
  EXPECT_EQ(r.mesh.positions[2], (Vec3d{7, 8, 9}));
  ASSERT_TRUE(r.mesh.hasNormals());
  EXPECT_EQ(r.mesh.normals[1], (Vec3d{0, 1, 0}));
  ASSERT_TRUE(r.mesh.hasUvs());
  EXPECT_EQ(r.mesh.uvs[0], (Vec2d{0.25, 0.75}));
  EXPECT_EQ(r.mesh.uvs[2], (Vec2d{1, 1}));
  ASSERT_EQ(r.mesh.faceCount(), 1u);
  EXPECT_EQ(r.mesh.faces[0], (Face{0, 1, 2}));
}

/// The layout of the ascii skip test, in binary, in both byte orders, with list properties in
/// skipped elements and in the vertex element itself.
TEST(PlyReader, SkipsUnknownPropertiesAndElementsInBinary) {
  for (const bool bigEndian : {false, true}) {
    SCOPED_TRACE(bigEndian ? "big endian" : "little endian");
    Bytes b(bigEndian);
    b.text(std::string("ply\nformat ") + (bigEndian ? "binary_big_endian" : "binary_little_endian") +
           " 1.0\n"
           "element material 1\nproperty uchar red\nproperty list uchar float weights\n"
           "element vertex 3\n"
           "property uchar red\nproperty float confidence\nproperty double x\nproperty list int short tags\n"
           "property int16 y\nproperty uint z\nproperty double texture_u\nproperty float texture_v\n"
           "element face 1\n"
           "property uchar flags\nproperty list uchar float texcoord\nproperty list ushort int vertex_indices\n"
           "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
           "end_header\n");
    b.put<std::uint8_t>(255).put<std::uint8_t>(2).put<float>(0.5f).put<float>(0.25f);
    const double xs[3] = {1.5, -2.25, 1e-3};
    for (int i = 0; i < 3; ++i) {
      b.put<std::uint8_t>(std::uint8_t(10 + i)).put<float>(0.5f).put<double>(xs[i]);
      b.put<std::int32_t>(i);
      for (int t = 0; t < i; ++t) b.put<std::int16_t>(std::int16_t(-t));
      b.put<std::int16_t>(std::int16_t(100 * i - 50)).put<std::uint32_t>(std::uint32_t(4000000000u - i));
      b.put<double>(0.125 * i).put<float>(0.5f * float(i));
    }
    b.put<std::uint8_t>(1).put<std::uint8_t>(2).put<float>(0.0f).put<float>(1.0f);
    b.put<std::uint16_t>(3).put<std::int32_t>(2).put<std::int32_t>(0).put<std::int32_t>(1);
    b.put<std::int32_t>(0).put<std::int32_t>(1);
    TempDir dir;
    writeFile(dir / "b.ply", b.str());
    const ReadResult r = readPly(dir / "b.ply");
    EXPECT_TRUE(r.warnings.empty());
    ASSERT_EQ(r.mesh.vertexCount(), 3u);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(r.mesh.positions[std::size_t(i)], (Vec3d{xs[i], 100.0 * i - 50, 4000000000.0 - i}));
      EXPECT_EQ(r.mesh.uvs[std::size_t(i)], (Vec2d{0.125 * i, 0.5 * i}));
    }
    EXPECT_FALSE(r.mesh.hasNormals());
    ASSERT_EQ(r.mesh.faceCount(), 1u);
    EXPECT_EQ(r.mesh.faces[0], (Face{2, 0, 1}));
  }
}

TEST(PlyReader, ReadsAHandMadeBigEndianFile) {
  Bytes b(true);
  b.text(
      "ply\nformat binary_big_endian 1.0\ncomment hand made\n"
      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n");
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5f}, {-1.25f, 1e6f, 3}};
  for (const auto& p : v) b.put<float>(p[0]).put<float>(p[1]).put<float>(p[2]).text("\x01\x02\x03");
  b.put<std::uint8_t>(3).put<std::int32_t>(0).put<std::int32_t>(1).put<std::int32_t>(2);
  b.put<std::uint8_t>(3).put<std::int32_t>(0).put<std::int32_t>(2).put<std::int32_t>(3);
  TempDir dir;
  writeFile(dir / "be.ply", b.str());
  const Mesh m = readPly(dir / "be.ply").mesh;
  ASSERT_EQ(m.vertexCount(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(m.positions[std::size_t(i)], (Vec3d{v[i][0], v[i][1], v[i][2]}));
  EXPECT_EQ(m.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 3}}));
}

TEST(PlyReader, ReadsElementsInAnyOrder) {
  TempDir dir;
  writeFile(dir / "o.ply",
            "ply\nformat ascii 1.0\nelement face 2\nproperty list uchar int vertex_indices\n"
            "element vertex 4\nproperty int x\nproperty int y\nproperty int z\nend_header\n"
            "3 0 1 2\n3 0 2 3\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n");
  const Mesh m = readPly(dir / "o.ply").mesh;
  EXPECT_EQ(m.vertexCount(), 4u);
  EXPECT_EQ(m.positions[2], (Vec3d{1, 1, 0}));
  EXPECT_EQ(m.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 3}}));

  Bytes b(false);
  b.text(
      "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list char uint8 vertex_indices\n"
      "element vertex 3\nproperty char x\nproperty ushort y\nproperty double z\nend_header\n");
  b.put<std::int8_t>(3).put<std::uint8_t>(2).put<std::uint8_t>(1).put<std::uint8_t>(0);
  for (int i = 0; i < 3; ++i) b.put<std::int8_t>(std::int8_t(-i)).put<std::uint16_t>(60000).put<double>(i * 0.5);
  writeFile(dir / "ob.ply", b.str());
  const Mesh mb = readPly(dir / "ob.ply").mesh;
  EXPECT_EQ(mb.positions[2], (Vec3d{-2, 60000, 1}));
  EXPECT_EQ(mb.faces, (std::vector<Face>{{2, 1, 0}}));
}

TEST(PlyReader, AcceptsAllUvAliases) {
  TempDir dir;
  for (const auto& [u, v] :
       std::vector<std::pair<std::string, std::string>>{{"u", "v"}, {"s", "t"}, {"texture_u", "texture_v"}}) {
    SCOPED_TRACE(u);
    writeFile(dir / "uv.ply",
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nproperty float " +
                  u + "\nproperty float " + v +
                  "\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                  "0 0 0 0 0\n1 0 0 0.5 0\n0 1 0 0 0.25\n3 0 1 2\n");
    const Mesh m = readPly(dir / "uv.ply").mesh;
    ASSERT_TRUE(m.hasUvs());
    EXPECT_EQ(m.uvs[1], (Vec2d{0.5, 0}));
    EXPECT_EQ(m.uvs[2], (Vec2d{0, 0.25}));
  }
}

TEST(PlyReader, WarnsAboutIncompleteNormalsAndDropsNonFiniteOnes) {
  TempDir dir;
  writeFile(dir / "n.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0 1 0\n1 0 0 1 0\n0 1 0 1 0\n3 0 1 2\n");
  ReadResult r = readPly(dir / "n.ply");
  EXPECT_FALSE(r.mesh.hasNormals());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_TRUE(contains(r.warnings[0], "nx, ny, nz"));

  writeFile(dir / "n2.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n0 0 0 0 0 1\n1 0 0 nan nan nan\n0 1 0 0 0 1\n"
            "3 0 1 2\n");
  r = readPly(dir / "n2.ply");
  EXPECT_FALSE(r.mesh.hasNormals());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_TRUE(contains(r.warnings[0], "normals"));
}

TEST(PlyReader, WarnsAboutBytesAfterTheLastElement) {
  TempDir dir;
  writePly(dir / "t.ply", makeSquare(false, false));
  writeFile(dir / "t.ply", test::readFile(dir / "t.ply") + "\n\n");
  const ReadResult r = readPly(dir / "t.ply");
  EXPECT_EQ(r.mesh.faceCount(), 2u);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_TRUE(contains(r.warnings[0], "ignored 2 bytes"));
}

TEST(PlyReader, ReportsProgressAndCanBeCancelled) {
  TempDir dir;
  writePly(dir / "g.ply", test::makeGrid(20, 20));
  const std::vector<double> fractions =
      test::fractionsThenCancel([&](const ReadOptions& o) { readPly(dir / "g.ply", o); });
  ASSERT_FALSE(fractions.empty());
  EXPECT_EQ(fractions.back(), 1.0);
}

TEST(PlyReader, ReadsTheSharedLegoMesh) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const ReadResult r = readPly(data / "meshes" / "disk" / "gc_lego.ply");
  EXPECT_EQ(r.mesh.vertexCount(), 1649u);
  EXPECT_EQ(r.mesh.faceCount(), 3072u);
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_NO_THROW(r.mesh.validate());
}

// --- malformed headers ---------------------------------------------------------------------------------

const std::string kTail =
    "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

TEST(PlyReader, RejectsAnEmptyFile) { EXPECT_TRUE(contains(plyError(""), "empty file")); }

TEST(PlyReader, RejectsAMissingMagic) {
  const std::string m = plyError("format ascii 1.0\n" + kTail);
  EXPECT_TRUE(contains(m, "line 1:")) << m;
  EXPECT_TRUE(contains(m, "not a PLY file")) << m;
  EXPECT_TRUE(contains(plyError("solid cube\n"), "line 1:"));
}

TEST(PlyReader, RejectsAnUnknownFormat) {
  const std::string m = plyError("ply\nformat binary_middle_endian 1.0\n" + kTail);
  EXPECT_TRUE(contains(m, "line 2:")) << m;
  EXPECT_TRUE(contains(m, "binary_middle_endian")) << m;
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 2.0\n" + kTail), "version"));
}

TEST(PlyReader, RejectsAMissingFormatLine) { EXPECT_TRUE(contains(plyError("ply\n" + kTail), "no 'format' line")); }

TEST(PlyReader, RejectsAnUnknownPropertyType) {
  const std::string m =
      plyError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty half y\nend_header\n0 0\n");
  EXPECT_TRUE(contains(m, "line 5:")) << m;
  EXPECT_TRUE(contains(m, "'half'")) << m;
}

TEST(PlyReader, RejectsAnUnknownListCountType) {
  const std::string m =
      plyError("ply\nformat ascii 1.0\nelement face 1\nproperty list uchar16 int vertex_indices\nend_header\n");
  EXPECT_TRUE(contains(m, "line 4:")) << m;
}

TEST(PlyReader, RejectsAnUnknownHeaderKeyword) {
  const std::string m = plyError("ply\nformat ascii 1.0\nelemnt vertex 3\n" + kTail);
  EXPECT_TRUE(contains(m, "line 3:")) << m;
  EXPECT_TRUE(contains(m, "'elemnt'")) << m;
}

TEST(PlyReader, RejectsAMissingEndHeader) {
  const std::string m =
      plyError("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n");
  EXPECT_TRUE(contains(m, "end_header")) << m;
  EXPECT_TRUE(contains(m, "line 6:")) << m;
}

TEST(PlyReader, RejectsAPropertyBeforeAnyElement) {
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\nproperty float x\n" + kTail), "line 3:"));
}

TEST(PlyReader, RejectsMalformedElementLines) {
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\nelement vertex\n" + kTail), "line 3:"));
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\nelement vertex -3\n" + kTail), "line 3:"));
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\nelement vertex 3x\n" + kTail), "line 3:"));
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\n" + kTail.substr(0, kTail.find("end_header")) + kTail),
                       "declared twice"));
}

TEST(PlyReader, RejectsAFloatListCountType) {
  const std::string m = plyError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list float int vertex_indices\nend_header\n");
  EXPECT_TRUE(contains(m, "line 8:")) << m;
  EXPECT_TRUE(contains(m, "not an integer type")) << m;
}

TEST(PlyReader, RejectsFloatVertexIndices) {
  const std::string m = plyError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar float vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_TRUE(contains(m, "line 8:")) << m;
  EXPECT_TRUE(contains(m, "must be integers")) << m;
}

TEST(PlyReader, RejectsAScalarVertexIndexProperty) {
  const std::string m = plyError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3\n");
  EXPECT_TRUE(contains(m, "must be a list")) << m;
}

TEST(PlyReader, RejectsAMissingCoordinate) {
  const std::string m = plyError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0\n1 0\n0 1\n3 0 1 2\n");
  EXPECT_TRUE(contains(m, "line 3:")) << m;
  EXPECT_TRUE(contains(m, "'y'")) << m;
}

TEST(PlyReader, RejectsAMissingVertexElement) {
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
                                "end_header\n3 0 1 2\n"),
                       "no 'vertex' element"));
}

TEST(PlyReader, RejectsFilesWithoutFaces) {
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"),
                       "no faces"));
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                "property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
                                "end_header\n0 0 0\n1 0 0\n0 1 0\n"),
                       "no faces"));
}

TEST(PlyReader, RejectsAFaceElementWithoutIndexList) {
  const std::string m = plyError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int corners\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_TRUE(contains(m, "line 7:")) << m;
}

// --- malformed ascii bodies --------------------------------------------------------------------------------

const std::string kAsciiHeader =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";  // 9 lines

TEST(PlyReader, RejectsTooFewAsciiValues) {
  const std::string m = plyError(kAsciiHeader + "0 0 0\n1 0\n0 1 0\n3 0 1 2\n");
  EXPECT_TRUE(contains(m, "line 11:")) << m;
  EXPECT_TRUE(contains(m, "vertex 1")) << m;
  EXPECT_TRUE(contains(m, "'z'")) << m;
  EXPECT_TRUE(contains(plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n"), "line 13:"));
}

TEST(PlyReader, RejectsTrailingGarbageOnAnAsciiLine) {
  const std::string m = plyError(kAsciiHeader + "0 0 0\n1 0 0 junk\n0 1 0\n3 0 1 2\n");
  EXPECT_TRUE(contains(m, "line 11:")) << m;
  EXPECT_TRUE(contains(m, "'junk'")) << m;
  EXPECT_TRUE(contains(plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2 3\n"), "line 13:"));
}

TEST(PlyReader, RejectsNonNumbersInAscii) {
  const std::string m = plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 x1 0\n3 0 1 2\n");
  EXPECT_TRUE(contains(m, "line 12:")) << m;
  EXPECT_TRUE(contains(m, "'x1'")) << m;
  EXPECT_TRUE(contains(plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n"), "line 13:"));
  EXPECT_TRUE(contains(plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n"), "line 13:"));
}

TEST(PlyReader, RejectsDataAfterTheLastAsciiElement) {
  EXPECT_TRUE(contains(plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n\n3 0 1 2\n"), "line 15:"));
}

TEST(PlyReader, RejectsAnAsciiFileThatEndsEarly) {
  // Blank padding lets the declared-size check pass; the reader then finds no face line.
  const std::string m = plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n\n\n\n");
  EXPECT_TRUE(contains(m, "line 15:")) << m;
  EXPECT_TRUE(contains(m, "file ends after 0 of 1 'face' entries")) << m;
  // Without padding the declared counts alone do not fit in the bytes left.
  EXPECT_TRUE(contains(plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n"), "line 7:"));
}

TEST(PlyReader, RejectsOutOfRangeIndicesNamingTheFaceAndLine) {
  std::string m = plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  EXPECT_TRUE(contains(m, "line 13:")) << m;
  EXPECT_TRUE(contains(m, "face 0 references vertex 3, but the file has 3 vertices")) << m;
  m = plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n");
  EXPECT_TRUE(contains(m, "line 13:")) << m;
  EXPECT_TRUE(contains(m, "negative")) << m;
}

TEST(PlyReader, RejectsFacesWithFewerThanThreeVertices) {
  EXPECT_TRUE(contains(plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n"), "needs at least 3"));
}

TEST(PlyReader, RejectsNonFiniteCoordinatesInAscii) {
  const std::string m = plyError(kAsciiHeader + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n");
  EXPECT_TRUE(contains(m, "line 11:")) << m;
  EXPECT_TRUE(contains(m, "vertex 1 has a non-finite coordinate")) << m;
  EXPECT_TRUE(contains(plyError(kAsciiHeader + "0 0 0\n1 0 0\n0 1 inf\n3 0 1 2\n"), "vertex 2"));
}

TEST(PlyReader, RejectsHugeAsciiListCounts) {
  const std::string m = plyError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n2000000 0 1 2\n");
  EXPECT_TRUE(contains(m, "line 13:")) << m;
  EXPECT_TRUE(contains(m, "2000000 items")) << m;
}

// --- malformed binary bodies ---------------------------------------------------------------------------------

const std::string kBinaryHeader =
    "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list int int vertex_indices\nend_header\n";

std::string binaryVertices(float nanAt = -1) {
  Bytes b(false);
  for (int i = 0; i < 3; ++i) b.put<float>(float(i)).put<float>(i == nanAt ? NAN : 1.0f).put<float>(0.0f);
  return b.str();
}

std::string binaryFace(std::int32_t n, std::vector<std::int32_t> indices) {
  Bytes b(false);
  b.put<std::int32_t>(n);
  for (const auto i : indices) b.put<std::int32_t>(i);
  return b.str();
}

TEST(PlyReader, RejectsOutOfRangeBinaryIndicesNamingTheByteOffset) {
  const std::size_t faceOffset = kBinaryHeader.size() + 36;
  std::string m = plyError(kBinaryHeader + binaryVertices() + binaryFace(3, {0, 1, 7}));
  EXPECT_TRUE(contains(m, "byte " + std::to_string(faceOffset) + ":")) << m;
  EXPECT_TRUE(contains(m, "face 0 references vertex 7, but the file has 3 vertices")) << m;
  m = plyError(kBinaryHeader + binaryVertices() + binaryFace(3, {0, -5, 1}));
  EXPECT_TRUE(contains(m, "byte " + std::to_string(faceOffset) + ":")) << m;
  EXPECT_TRUE(contains(m, "negative")) << m;
}

TEST(PlyReader, RejectsTruncatedBinaryData) {
  const std::string full = kBinaryHeader + binaryVertices() + binaryFace(3, {0, 1, 2});
  // Cut inside the face: the header check passes (1 face needs at least 4 bytes), the read fails.
  std::string m = plyError(full.substr(0, full.size() - 2));
  EXPECT_TRUE(contains(m, "byte " + std::to_string(kBinaryHeader.size() + 36) + ":")) << m;
  EXPECT_TRUE(contains(m, "truncated")) << m;
  EXPECT_TRUE(contains(m, "face 0 of 1")) << m;
  // Cut inside the vertices: fails before reading (the declared counts need more bytes).
  m = plyError(full.substr(0, kBinaryHeader.size() + 20));
  EXPECT_TRUE(contains(m, "line 3:")) << m;
  EXPECT_TRUE(contains(m, "only 20 bytes follow the header")) << m;
}

TEST(PlyReader, RejectsAbsurdOrNegativeBinaryListCounts) {
  std::string m = plyError(kBinaryHeader + binaryVertices() + binaryFace(2000000, {0, 1, 2}));
  EXPECT_TRUE(contains(m, "byte " + std::to_string(kBinaryHeader.size() + 36) + ":")) << m;
  EXPECT_TRUE(contains(m, "2000000 items")) << m;
  m = plyError(kBinaryHeader + binaryVertices() + binaryFace(-3, {0, 1, 2}));
  EXPECT_TRUE(contains(m, "-3 items")) << m;
}

TEST(PlyReader, RejectsNonFiniteBinaryCoordinates) {
  const std::string m = plyError(kBinaryHeader + binaryVertices(2) + binaryFace(3, {0, 1, 2}));
  EXPECT_TRUE(contains(m, "byte " + std::to_string(kBinaryHeader.size() + 24) + ":")) << m;
  EXPECT_TRUE(contains(m, "vertex 2 has a non-finite coordinate")) << m;
}

TEST(PlyReader, RejectsATrillionVerticesBeforeAllocating) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string m = plyError(header + binaryVertices() + binaryFace(3, {0, 1, 2}));
  EXPECT_TRUE(contains(m, "line 3:")) << m;
  EXPECT_TRUE(contains(m, "1000000000000")) << m;
  // The same in ascii, and a face count the file cannot hold.
  EXPECT_TRUE(contains(plyError("ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\n"
                                "property float y\nproperty float z\nelement face 1\n"
                                "property list uchar int vertex_indices\nend_header\n0 0 0\n"),
                       "line 3:"));
  const std::string faces =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 99999999999\nproperty list uchar int vertex_indices\nend_header\n";
  EXPECT_TRUE(contains(plyError(faces + binaryVertices() + binaryFace(3, {0, 1, 2})), "line 7:"));
}

TEST(PlyReader, MissingFileIsAnIoError) {
  TempDir dir;
  errorOf([&] { readPly(dir / "missing.ply"); }, Status::Io);
}

}  // namespace
}  // namespace unfurl::segment
