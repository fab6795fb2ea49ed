#include <gtest/gtest.h>

#include <cstring>
#include <initializer_list>
#include <random>
#include <string>
#include <vector>

#include "mesh_io_fixtures.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/io.hpp"

using namespace unfurl;
using namespace unfurl::segment;
using namespace std::string_literals;

namespace {

using test::expectError;

/// Expects readOff of `text` (in bad.off) to fail naming the file, `line` (when not 0) and `what`.
void expectInvalidOff(const std::string& text, std::size_t line, const std::string& what) {
  test::expectInvalidMeshText([](const auto& path) { readOff(path); }, "bad.off", text, line, what);
}

ReadResult readText(const std::string& text) {
  test::TempDir dir;
  test::writeFile(dir / "m.off", text);
  return readOff(dir / "m.off");
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }
bool sameBits(Vec3d a, Vec3d b) { return sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z); }
bool sameBits(Vec2d a, Vec2d b) { return sameBits(a.x, b.x) && sameBits(a.y, b.y); }

// Every test file must be long enough for its declared counts (the reader checks that first).
const std::string kSquare = "0.0 0.0 0.0\n1.0 0.0 0.0\n1.0 1.0 0.0\n0.0 1.0 0.0\n";

}  // namespace

TEST(OffReader, ReadsPlainOff) {
  const ReadResult r = readText("OFF\n4 2 0\n" + kSquare + "3 0 1 2\n3 0 2 3\n");
  EXPECT_EQ(r.format, MeshFormat::Off);
  ASSERT_EQ(r.mesh.vertexCount(), 4u);
  EXPECT_EQ(r.mesh.positions[2], (Vec3d{1, 1, 0}));
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 3}}));
  EXPECT_FALSE(r.mesh.hasNormals());
  EXPECT_FALSE(r.mesh.hasUvs());
  EXPECT_TRUE(r.warnings.empty());
}

TEST(OffReader, AcceptsCountsOnTheHeaderLineAndWithoutEdgeCount) {
  EXPECT_EQ(readText("OFF 4 2 0\n" + kSquare + "3 0 1 2\n3 0 2 3\n").mesh.faceCount(), 2u);
  EXPECT_EQ(readText("OFF\n4 2\n" + kSquare + "3 0 1 2\n3 0 2 3\n").mesh.faceCount(), 2u);
}

TEST(OffReader, SkipsCommentsAndBlankLinesEverywhere) {
  const ReadResult r = readText(
      "# written by a tool\n\n#another\nOFF # header\n# counts next\n4 1 0\n\n"
      "0 0 0 # first vertex\n1 0 0\n\n# more\n1 1 0\n0 1 0\n"
      "4 0 1 2 3 # a quad\n\n# End of OFF #\n");
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 3}}));
}

TEST(OffReader, FanTriangulatesPolygons) {
  const ReadResult r = readText("OFF\n5 1 0\n" + kSquare + "0.5 2 0\n5 0 1 2 4 3\n");
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 4}, {0, 4, 3}}));
}

TEST(OffReader, IgnoresVertexAndFaceColours) {
  const ReadResult r = readText(
      "COFF\n4 3 0\n"
      "0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n0 1 0 9 9 9 255\n"
      "3 0 1 2 255 0 0\n"        // rgb
      "3 0 2 3 0.1 0.2 0.3 1\n"  // rgba
      "3 1 2 3 7\n");            // colour-map index
  EXPECT_EQ(r.mesh.positions[1], (Vec3d{1, 0, 0}));
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 3}, {1, 2, 3}}));
  EXPECT_FALSE(r.mesh.hasNormals());
  // Plain OFF with extra vertex values (colours some writers add) is read the same way.
  EXPECT_EQ(readText("OFF\n3 1 0\n0 0 0 1 1 1\n1 0 0 1 1 1\n0 1 0 1 1 1\n3 0 1 2\n").mesh.vertexCount(), 3u);
}

TEST(OffReader, UsesNormalsOfNoff) {
  const ReadResult r = readText("NOFF\n3 1 0\n0 0 0 0 0 2\n1 0 0 0 3 4\n0 1 0 0 0 1\n3 0 1 2\n");
  ASSERT_TRUE(r.mesh.hasNormals());
  EXPECT_EQ(r.mesh.normals[0], (Vec3d{0, 0, 1}));
  EXPECT_DOUBLE_EQ(r.mesh.normals[1].y, 0.6);
  EXPECT_DOUBLE_EQ(r.mesh.normals[1].z, 0.8);
  EXPECT_EQ(r.mesh.normals[2], (Vec3d{0, 0, 1}));
}

TEST(OffReader, UsesTextureCoordinatesOfStoff) {
  const ReadResult r = readText("STOFF\n3 1 0\n0 0 0 0.5 0.25\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n");
  ASSERT_TRUE(r.mesh.hasUvs());
  EXPECT_EQ(r.mesh.uvs[0], (Vec2d{0.5, 0.25}));
  EXPECT_EQ(r.mesh.uvs[2], (Vec2d{0, 1}));
  // With normals and RGBA or RGB colours in between, the texture coordinates come last.
  const ReadResult all = readText(
      "STCNOFF\n3 1 0\n0 0 0 0 0 1 1 0 0 1 0.5 0.25\n1 0 0 0 0 1 0 1 0 1 0\n0 1 0 0 0 1 0 0 1 1 0 1\n3 0 1 2\n");
  ASSERT_TRUE(all.mesh.hasUvs());
  ASSERT_TRUE(all.mesh.hasNormals());
  EXPECT_EQ(all.mesh.uvs[0], (Vec2d{0.5, 0.25}));
  EXPECT_EQ(all.mesh.uvs[1], (Vec2d{1, 0}));
  EXPECT_EQ(all.mesh.normals[1], (Vec3d{0, 0, 1}));
}

TEST(OffReader, AcceptsAMissingHeaderKeyword) {
  EXPECT_EQ(readText("3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").mesh.faceCount(), 1u);
}

namespace {

/// Files readOff must refuse.
const test::InvalidMeshText kInvalidOff[] = {
    {"TruncatedVertices",
     "OFF\n4 2 0\n0.000000000 0.000000000 0.000000000\n1.000000000 0.000000000 0.000000000\n"
     "1.000000000 1.000000000 0.000000000\n",
     5, "truncated: the header declares 4 vertices, found 3"},
    {"TruncatedFaces", "OFF\n4 2 0\n" + kSquare + "3 0 1 2\n", 7, "declares 2 faces, found 1"},
    {"CountsLargerThanTheFileBeforeAllocating1", "OFF\n1000000 2000000 0\n0 0 0\n3 0 0 0\n", 2, "only 14 bytes follow"},
    // Beyond the 32-bit index limit too: a short file is truncated (a lying header), not a mesh too
    // big for unfurl (OutOfMemory is for counts the file's bytes could hold).
    {"CountsLargerThanTheFileBeforeAllocating2", "OFF\n1000000000000 1 0\n0 0 0\n", 2,
     "truncated: the header declares 1000000000000 vertices"},
    {"CountsLargerThanTheFileBeforeAllocating3", "OFF\n1 42949672951 0\n0 0 0\n", 2, "42949672951 faces"},
    {"VerticesWithTooFewValues1", "OFF\n3 1 0\n0 0 0\n1.00000 0.00000\n0 1 0\n3 0 1 2\n", 4, "vertex needs 3 values"},
    {"VerticesWithTooFewValues2", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0\n0 1 0 0 0 1\n3 0 1 2\n", 4, "x y z nx ny nz"},
    {"VerticesWithTooManyValues", "OFF\n3 1 0\n0 0 0\n1 0 0 1 2 3 4 5 6 7 8 9 10\n0 1 0\n3 0 1 2\n", 4,
     "too many values"},
    {"FacesWithTooManyValues", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 1 1 1 1 1\n", 6, "too many values"},
    {"FacesWithTooFewIndices", "OFF\n4 1 0\n" + kSquare + "4 0 1 2\n", 7, "declares 4 corners but lists 3"},
    {"IndicesOutOfRange1", "OFF\n4 2 0\n" + kSquare + "3 0 1 2\n3 0 2 4\n", 8,
     "references vertex 4, but the file has 4"},
    {"IndicesOutOfRange2", "OFF\n4 1 0\n" + kSquare + "3 0 -1 2\n", 7, "references vertex -1"},
    {"FacesWithFewerThanThreeCorners", "OFF\n4 1 0\n" + kSquare + "2 0 1\n", 7, "at least 3 corners, found 2"},
    {"MalformedNumbers1", "OFF\n3 1 0\n0 0 0\n1 0,5 0\n0 1 0\n3 0 1 2\n", 4, "malformed number '0,5'"},
    {"MalformedNumbers2", "OFF\nthree 1 0\n", 2, "malformed count 'three'"},
    {"MalformedNumbers3", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2.5\n", 6, "malformed vertex index '2.5'"},
    {"NonFiniteCoordinates1", "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", 4, "non-finite vertex coordinate"},
    {"NonFiniteCoordinates2", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 inf 0\n3 0 1 2\n", 5, "non-finite vertex coordinate"},
    {"OtherDimensions1", "4OFF\n3 1 0\n0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1 2\n", 1, "only 3D vertices"},
    {"OtherDimensions2", "nOFF\n2\n3 1 0\n0 0\n1 0\n0 1\n3 0 1 2\n", 1, "only 3D vertices"},
    {"BinaryOff", "OFF BINARY\n"s + std::string(40, '\0'), 1, "binary OFF is not supported"},
    {"OtherFiles1", "ply\nformat ascii 1.0\n", 1, "not an OFF file"},
    {"OtherFiles2", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1\x01 0\n3 0 1 2\n", 5, "not a text file"},
    {"DataAfterTheLastFace", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n", 7,
     "unexpected data after the last face"},
};

class OffReaderRejects : public testing::TestWithParam<test::InvalidMeshText> {};

}  // namespace

TEST_P(OffReaderRejects, TheFileNamingTheLineAndTheProblem) {
  expectInvalidOff(GetParam().text, GetParam().line, GetParam().what);
}

INSTANTIATE_TEST_SUITE_P(Cases, OffReaderRejects, testing::ValuesIn(kInvalidOff), test::caseName);

TEST(OffReader, RejectsEmptyFilesAndFilesWithoutFaces) {
  test::TempDir dir;
  test::writeFile(dir / "empty.off", "");
  expectError([&] { readOff(dir / "empty.off"); }, Status::InvalidInput, {"empty.off", "empty"});
  expectInvalidOff("# nothing\n\n", 2, "no OFF header");
  expectInvalidOff("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", 2, "declares no faces");
  expectInvalidOff("OFF\n", 1, "file ends before the vertex and face counts");
}

TEST(OffReader, MissingFileIsAnIoError) {
  test::TempDir dir;
  expectError([&] { readOff(dir / "nowhere.off"); }, Status::Io, {"nowhere.off"});
}

TEST(OffWriter, RoundTripIsBitExact) {
  Mesh mesh = test::makeGrid(6, 3, 0.1);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Vec3d& p : mesh.positions) p = {p.x * 1e8 + u(rng), p.y / 3.0, u(rng) * 1e-200};
  mesh.positions[3].z = -0.0;
  test::TempDir dir;
  writeOff(dir / "plain.off", mesh);
  const ReadResult plain = readOff(dir / "plain.off");
  EXPECT_TRUE(test::readFile(dir / "plain.off").rfind("OFF\n28 36 0\n", 0) == 0);
  ASSERT_EQ(plain.mesh.vertexCount(), mesh.vertexCount());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v)
    EXPECT_TRUE(sameBits(plain.mesh.positions[v], mesh.positions[v]));
  EXPECT_EQ(plain.mesh.faces, mesh.faces);
  EXPECT_FALSE(plain.mesh.hasNormals());

  // Normals and uvs are written as STNOFF and come back unchanged.
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    mesh.normals.push_back(normalized(Vec3d{u(rng), u(rng), 1.5 + u(rng)}));
    mesh.uvs.push_back({u(rng), u(rng) * 1e-9});
  }
  writeOff(dir / "full.off", mesh);
  EXPECT_TRUE(test::readFile(dir / "full.off").rfind("STNOFF\n", 0) == 0);
  const ReadResult full = readOff(dir / "full.off");
  ASSERT_TRUE(full.mesh.hasNormals());
  ASSERT_TRUE(full.mesh.hasUvs());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    EXPECT_TRUE(sameBits(full.mesh.positions[v], mesh.positions[v])) << v;
    EXPECT_TRUE(sameBits(full.mesh.normals[v], mesh.normals[v])) << v;
    EXPECT_TRUE(sameBits(full.mesh.uvs[v], mesh.uvs[v])) << v;
  }
  EXPECT_EQ(full.mesh.faces, mesh.faces);
}

TEST(OffWriter, RejectsMeshesItCouldNotReadBack) {
  test::TempDir dir;
  Mesh mesh = test::makeTetrahedron();
  mesh.normals.assign(4, Vec3d{0, 0, 1});
  mesh.normals[3].x = INFINITY;
  expectError([&] { writeOff(dir / "n.off", mesh); }, Status::InvalidInput, {"n.off", "vertex 3", "normal"});
  EXPECT_FALSE(std::filesystem::exists(dir / "n.off"));
}

TEST(OffReader, ReadsSharedMeshes) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  // Comments before the header and between the sections.
  const ReadResult oblong = readOff(data / "meshes/negative/cgal_oblong-shuffled.off");
  EXPECT_EQ(oblong.mesh.vertexCount(), 424u);
  EXPECT_EQ(oblong.mesh.faceCount(), 840u);
  // COFF with vertex colours.
  const ReadResult plane = readOff(data / "meshes/disk/cgal_plane.off");
  EXPECT_EQ(plane.mesh.vertexCount(), 841u);
  EXPECT_EQ(plane.mesh.faceCount(), 1600u);
  // 784 quads → 1568 triangles.
  const ReadResult tunnel = readOff(data / "meshes/negative/igl_halftunnel.off");
  EXPECT_EQ(tunnel.mesh.vertexCount(), 831u);
  EXPECT_EQ(tunnel.mesh.faceCount(), 1568u);
}
