#include <gtest/gtest.h>

#include <array>
#include <cmath>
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

namespace {

using test::expectError;

using Triangle = std::array<float, 9>;  // three corners x y z

void appendU32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out += char((v >> (8 * i)) & 0xff);
}
void appendF32(std::string& out, float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  appendU32(out, bits);
}

/// A binary STL (little endian) with `header` (padded to 80 bytes) and zero normals.
std::string binaryStl(const std::vector<Triangle>& triangles, const std::string& header = "test binary") {
  std::string out = header;
  out.resize(80, ' ');
  appendU32(out, std::uint32_t(triangles.size()));
  for (const Triangle& t : triangles) {
    for (int i = 0; i < 3; ++i) appendF32(out, 0.0f);
    for (float c : t) appendF32(out, c);
    out += std::string(2, '\0');
  }
  return out;
}

std::string asciiFacet(const Triangle& t) {
  std::string out = "  facet normal 0 0 1\n    outer loop\n";
  for (int c = 0; c < 3; ++c) {
    out += "      vertex " + std::to_string(t[3 * c]) + " " + std::to_string(t[3 * c + 1]) + " " +
           std::to_string(t[3 * c + 2]) + "\n";
  }
  return out + "    endloop\n  endfacet\n";
}

const std::vector<Triangle> kTwoTriangles = {Triangle{0, 0, 0, 1, 0, 0, 1, 1, 0}, Triangle{0, 0, 0, 1, 1, 0, 0, 1, 0}};

ReadResult readBytes(const std::string& bytes, const ReadOptions& options = {}) {
  test::TempDir dir;
  test::writeFile(dir / "m.stl", bytes);
  return readStl(dir / "m.stl", options);
}

void expectInvalidStl(const std::string& bytes, const std::vector<std::string>& parts) {
  test::TempDir dir;
  const auto path = dir / "bad.stl";
  test::writeFile(path, bytes);
  try {
    readStl(path);
    ADD_FAILURE() << "no exception thrown";
  } catch (const Error& e) {
    EXPECT_EQ(e.status(), Status::InvalidInput) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.stl"), std::string::npos) << e.what();
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << "'" << part << "' not in: " << e.what();
    }
  }
}

/// Corner positions of every face, in order (what STL stores).
std::vector<Vec3d> cornerPositions(const Mesh& mesh) {
  std::vector<Vec3d> out;
  for (const Face& f : mesh.faces)
    for (std::uint32_t v : f) out.push_back(mesh.positions[v]);
  return out;
}

/// p rounded to float32. Each value goes through a volatile float: GCC 12.2's SLP vectorizer
/// drops the rounding of `Vec3d{double(float(x)), double(float(y)), ...}` (a miscompile seen at -O2).
double roundToFloat(double v) {
  volatile float f = float(v);
  return double(f);
}
Vec3d toFloat(Vec3d p) { return {roundToFloat(p.x), roundToFloat(p.y), roundToFloat(p.z)}; }

/// A grid with awkward coordinates that are not float32-exact.
Mesh makeAwkwardGrid() {
  Mesh mesh = test::makeGrid(7, 5, 0.37);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Vec3d& p : mesh.positions) p = {p.x * 1000.0 + u(rng), p.y / 7.0, u(rng) * 1e-5};
  return mesh;
}

/// Expects `r`, read from an STL file written from `mesh`, to have its vertex and face counts and
/// every face corner at its position rounded to float32.
void expectFloat32CornersOf(const Mesh& mesh, const ReadResult& r) {
  EXPECT_EQ(r.mesh.vertexCount(), mesh.vertexCount());
  ASSERT_EQ(r.mesh.faceCount(), mesh.faceCount());
  const std::vector<Vec3d> expected = cornerPositions(mesh);
  const std::vector<Vec3d> actual = cornerPositions(r.mesh);
  for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(actual[i], toFloat(expected[i])) << "corner " << i;
}

}  // namespace

TEST(StlReader, ReadsBinaryAndWeldsBitIdenticalCornersInFirstOccurrenceOrder) {
  const ReadResult r = readBytes(binaryStl(kTwoTriangles));
  EXPECT_EQ(r.format, MeshFormat::Stl);
  ASSERT_EQ(r.mesh.vertexCount(), 4u);
  EXPECT_EQ(r.mesh.positions[0], (Vec3d{0, 0, 0}));
  EXPECT_EQ(r.mesh.positions[1], (Vec3d{1, 0, 0}));
  EXPECT_EQ(r.mesh.positions[2], (Vec3d{1, 1, 0}));
  EXPECT_EQ(r.mesh.positions[3], (Vec3d{0, 1, 0}));
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 3}}));
  EXPECT_FALSE(r.mesh.hasNormals());
  EXPECT_TRUE(r.warnings.empty());
}

TEST(StlReader, WeldsNegativeZeroWithPositiveZero) {
  const ReadResult r =
      readBytes(binaryStl({Triangle{0, 0, 0, 1, 0, 0, 1, 1, 0}, Triangle{-0.0f, 0, -0.0f, 1, 1, 0, 0, 1, 0}}));
  EXPECT_EQ(r.mesh.vertexCount(), 4u);
}

TEST(StlReader, WeldsOnlyBitIdenticalCornersByDefault) {
  const float nudged = std::nextafter(1.0f, 2.0f);
  const std::vector<Triangle> triangles = {Triangle{0, 0, 0, 1, 0, 0, 1, 1, 0},
                                           Triangle{0, 0, 0, nudged, 1, 0, 0, 1, 0}};
  EXPECT_EQ(readBytes(binaryStl(triangles)).mesh.vertexCount(), 5u);
}

TEST(StlReader, WeldsWithinTheToleranceWhenGiven) {
  const std::vector<Triangle> triangles = {Triangle{0, 0, 0, 1, 0, 0, 1, 1, 0},
                                           Triangle{0.0004f, 0, 0, 1, 1.0003f, 0, 0, 1, 0},
                                           Triangle{5, 5, 5, 5.002f, 5, 5, 5, 5.002f, 5}};
  ReadOptions options;
  options.stlWeldTolerance = 1e-3;
  const ReadResult r = readBytes(binaryStl(triangles), options);
  // The nudged corners join the earlier vertices (and keep their positions); 5.002 is too far.
  ASSERT_EQ(r.mesh.vertexCount(), 7u);
  EXPECT_EQ(r.mesh.faces[1], (Face{0, 2, 3}));
  EXPECT_EQ(r.mesh.positions[0], (Vec3d{0, 0, 0}));
  EXPECT_EQ(r.mesh.positions[2], (Vec3d{1, 1, 0}));
  EXPECT_EQ(r.mesh.faces[2], (Face{4, 5, 6}));
  EXPECT_EQ(readBytes(binaryStl(triangles)).mesh.vertexCount(), 9u);  // exact welding
}

TEST(StlReader, ToleranceWeldingJoinsTheLowestIndexVertexInRange) {
  // Corner (0.9, 0, 0) is within 1 of vertex 0 (distance 0.9) and of vertex 1 (distance 0.6): the
  // lowest index wins, whatever the distance, so the result does not depend on the search order.
  const std::vector<Triangle> triangles = {Triangle{0, 0, 0, 1.5f, 0, 0, 0, 3, 0},
                                           Triangle{0.9f, 0, 0, 3, 3, 0, 0, 6, 0}};
  ReadOptions options;
  options.stlWeldTolerance = 1.0;
  const ReadResult r = readBytes(binaryStl(triangles), options);
  EXPECT_EQ(r.mesh.faces[1][0], 0u);
}

TEST(StlReader, ToleranceWeldingMatchesABruteForceOracle) {
  // Jittered copies of a few points, many of them straddling grid cell boundaries (negative too).
  const double tolerance = 0.5;
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> pick(0, 39);
  std::uniform_real_distribution<float> jitter(-0.3f, 0.3f);
  std::vector<std::array<float, 3>> bases;
  for (int i = 0; i < 40; ++i)
    bases.push_back({float(i % 5) - 2.0f, float(i / 5 % 4) - 1.5f, float(i % 3) * 0.9f - 1.0f});
  std::vector<Triangle> triangles(300);
  std::vector<std::array<float, 3>> corners;
  for (Triangle& t : triangles) {
    for (int c = 0; c < 3; ++c) {
      const auto& b = bases[pick(rng)];
      for (int k = 0; k < 3; ++k) t[3 * c + k] = b[k] + jitter(rng);
      corners.push_back({t[3 * c], t[3 * c + 1], t[3 * c + 2]});
    }
  }
  // Oracle: each corner joins the lowest-index earlier vertex within the tolerance.
  std::vector<Vec3d> vertices;
  std::vector<std::uint32_t> expected;
  for (const auto& c : corners) {
    const Vec3d p{c[0], c[1], c[2]};
    std::uint32_t found = std::uint32_t(vertices.size());
    for (std::uint32_t v = 0; v < vertices.size(); ++v) {
      if (squaredNorm(vertices[v] - p) <= tolerance * tolerance) {
        found = v;
        break;
      }
    }
    if (found == vertices.size()) vertices.push_back(p);
    expected.push_back(found);
  }
  ReadOptions options;
  options.stlWeldTolerance = tolerance;
  const ReadResult r = readBytes(binaryStl(triangles), options);
  EXPECT_EQ(r.mesh.positions, vertices);
  ASSERT_EQ(r.mesh.faceCount(), triangles.size());
  for (std::size_t i = 0; i < corners.size(); ++i) EXPECT_EQ(r.mesh.faces[i / 3][i % 3], expected[i]) << "corner " << i;
  EXPECT_LT(vertices.size(), 200u);  // the test really welds
}

TEST(StlReader, KeepsTrianglesWhoseCornersWeldTogether) {
  const std::vector<Triangle> triangles = {Triangle{0, 0, 0, 1, 0, 0, 1, 1, 0}, Triangle{2, 2, 2, 2, 2, 2, 3, 3, 3}};
  const ReadResult r = readBytes(binaryStl(triangles));
  ASSERT_EQ(r.mesh.faceCount(), 2u);
  EXPECT_EQ(r.mesh.faces[1], (Face{3, 3, 4}));
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("1 triangles have corners welded"), std::string::npos) << r.warnings[0];
}

TEST(StlReader, ReadsBinaryWhoseHeaderStartsWithSolid) {
  const ReadResult r = readBytes(binaryStl(kTwoTriangles, "solid looks like ascii"));
  EXPECT_EQ(r.mesh.vertexCount(), 4u);
  EXPECT_EQ(r.mesh.faceCount(), 2u);
}

TEST(StlReader, ReadsAscii) {
  const ReadResult r =
      readBytes("solid square\n" + asciiFacet(kTwoTriangles[0]) + asciiFacet(kTwoTriangles[1]) + "endsolid square\n");
  ASSERT_EQ(r.mesh.vertexCount(), 4u);
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 3}}));
  EXPECT_EQ(r.mesh.positions[3], (Vec3d{0, 1, 0}));
}

TEST(StlReader, ReadsAsciiWithSeveralSolidsAndLooseLayout) {
  const std::string text = "solid first part\n" + asciiFacet(kTwoTriangles[0]) +
                           "endsolid first part\n\n"
                           "SOLID second\r\n"
                           "FACET NORMAL 0 0 1 OUTER LOOP VERTEX 0 0 0 VERTEX 1 1 0\r\n"
                           "\tvertex 0 1 0 endloop endfacet\r\n"
                           "endsolid\n";
  const ReadResult r = readBytes(text);
  EXPECT_EQ(r.mesh.vertexCount(), 4u);
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}, {0, 2, 3}}));
}

TEST(StlReader, RejectsTruncatedBinaryNamingTheTriangle) {
  std::string bytes = binaryStl({kTwoTriangles[0], kTwoTriangles[1], kTwoTriangles[0]});
  bytes.resize(bytes.size() - 30);
  expectInvalidStl(bytes,
                   {"byte 80:", "declares 3 triangles (234 bytes)", "has 204 bytes", "truncated inside triangle 2"});
}

TEST(StlReader, RejectsACountThatDoesNotMatchTheSize) {
  std::string bytes = binaryStl(kTwoTriangles);
  bytes += std::string(10, '\0');
  expectInvalidStl(bytes, {"byte 80:", "declares 2 triangles", "does not match the size"});
  // A binary header starting with "solid" (count bytes hold NULs) is not mistaken for ascii.
  std::string solid = binaryStl(kTwoTriangles, "solid binary");
  solid.resize(solid.size() - 50);
  expectInvalidStl(solid, {"byte 80:", "declares 2 triangles", "truncated inside triangle 1"});
}

TEST(StlReader, RejectsNonFiniteBinaryCoordinatesNamingByteAndTriangle) {
  std::vector<Triangle> triangles = kTwoTriangles;
  triangles[1][5] = NAN;  // triangle 1, corner 1, z
  expectInvalidStl(binaryStl(triangles), {"byte 158:", "triangle 1", "corner 1", "non-finite"});
  triangles[1][5] = 0;
  triangles[0][0] = INFINITY;
  expectInvalidStl(binaryStl(triangles), {"byte 96:", "triangle 0", "non-finite"});
}

TEST(StlReader, RejectsBinaryWithoutTriangles) { expectInvalidStl(binaryStl({}), {"byte 80:", "no triangles"}); }

TEST(StlReader, RejectsNonFiniteAsciiCoordinates) {
  expectInvalidStl(
      "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 nan 0\nvertex 0 1 0\nendloop\n"
      "endfacet\nendsolid s\n",
      {"line 5:", "non-finite"});
}

TEST(StlReader, RejectsWrongAsciiKeywords) {
  expectInvalidStl(
      "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\n"
      "endface\nendsolid s\n",
      {"line 8:", "expected 'endfacet'", "'endface'"});
  expectInvalidStl("solid s\nfacet normal 0 0 1\ninner loop\n", {"line 3:", "expected 'outer'"});
  expectInvalidStl("solid s\nfacet 0 0 1\n", {"line 2:", "expected 'normal'"});
  expectInvalidStl("solid s\npolygon\n", {"line 2:", "expected 'facet' or 'endsolid'"});
  expectInvalidStl("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertice 0 1 0\n",
                   {"line 6:", "expected 'vertex' or 'endloop'"});
}

TEST(StlReader, RejectsLoopsWithoutThreeVertices) {
  expectInvalidStl("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n",
                   {"line 6:", "has 2 vertices"});
  expectInvalidStl(
      "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
      "vertex 1 1 0\nendloop\nendfacet\nendsolid\n",
      {"line 7:", "more than 3 vertices"});
}

TEST(StlReader, RejectsMalformedAsciiNumbers) {
  expectInvalidStl("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1,5 0\n",
                   {"line 6:", "malformed", "'1,5'"});
  expectInvalidStl("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1e60 0 0\n", {"line 5:", "'1e60'"});
}

TEST(StlReader, RejectsTruncatedAscii) {
  expectInvalidStl("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n", {"line 5:", "file ends"});
  expectInvalidStl("solid s\n" + asciiFacet(kTwoTriangles[0]), {"missing 'endsolid'"});
}

TEST(StlReader, RejectsAsciiWithoutFacetsOrWithBinaryBytes) {
  expectInvalidStl("solid empty\nendsolid empty\n", {"line 2:", "no facets"});
  expectInvalidStl("solid s\nfacet normal 0 0 1\n\x01\x02\x03\n", {"line 3:", "not a text file"});
  expectInvalidStl("solid s\n" + asciiFacet(kTwoTriangles[0]) + "endsolid s\ngarbage\n",
                   {"line 10:", "expected 'solid'"});
}

TEST(StlReader, RejectsFilesThatAreNotStl) {
  expectInvalidStl("hello world\n", {"not an STL file", "does not start with 'solid'"});
  expectInvalidStl(std::string(200, 'x'), {"byte 80:", "not ascii STL either"});
  test::TempDir dir;
  test::writeFile(dir / "empty.stl", "");
  expectError([&] { readStl(dir / "empty.stl"); }, Status::InvalidInput, {"empty.stl", "empty"});
}

TEST(StlReader, RejectsANegativeWeldTolerance) {
  ReadOptions options;
  options.stlWeldTolerance = -1.0;
  test::TempDir dir;
  test::writeFile(dir / "m.stl", binaryStl(kTwoTriangles));
  expectError([&] { readStl(dir / "m.stl", options); }, Status::InvalidInput, {"m.stl", "stlWeldTolerance"});
}

TEST(StlReader, ReportsProgressAndCanBeCancelled) {
  for (const bool binary : {true, false}) {
    test::TempDir dir;
    writeStl(dir / "m.stl", test::makeGrid(3, 3), binary);
    const std::vector<double> fractions = test::fractionsThenCancel(
        [&](const ReadOptions& o) { EXPECT_EQ(readStl(dir / "m.stl", o).mesh.faceCount(), 18u); });
    test::expectFromZeroToOne(fractions);
  }
}

TEST(StlReader, MissingFileIsAnIoError) {
  test::TempDir dir;
  expectError([&] { readStl(dir / "nowhere.stl"); }, Status::Io, {"nowhere.stl"});
}

TEST(StlWriter, BinaryRoundTripKeepsFloat32PositionsAndFaces) {
  const Mesh mesh = makeAwkwardGrid();
  test::TempDir dir;
  writeStl(dir / "m.stl", mesh);
  const std::string bytes = test::readFile(dir / "m.stl");
  ASSERT_EQ(bytes.size(), 84u + 50u * mesh.faceCount());
  EXPECT_NE(bytes.rfind("solid", 0), 0u);  // the header must not look like ascii
  const ReadResult r = readStl(dir / "m.stl");
  ASSERT_NO_FATAL_FAILURE(expectFloat32CornersOf(mesh, r));
  // A float32-exact mesh whose vertices are numbered in first-occurrence order comes back identical.
  writeStl(dir / "m2.stl", r.mesh);
  const ReadResult second = readStl(dir / "m2.stl");
  EXPECT_EQ(second.mesh.positions, r.mesh.positions);
  EXPECT_EQ(second.mesh.faces, r.mesh.faces);
}

TEST(StlWriter, BinaryStoresUnitFaceNormals) {
  test::TempDir dir;
  writeStl(dir / "t.stl", test::makeTetrahedron());
  const std::string bytes = test::readFile(dir / "t.stl");
  // Face 3 of the tetrahedron: (1,0,0), (0,1,0), (0,0,1) → normal (1,1,1)/√3.
  float normal[3];
  std::memcpy(normal, bytes.data() + 84 + 3 * 50, sizeof(normal));
  for (float n : normal) EXPECT_NEAR(n, 1.0 / std::sqrt(3.0), 1e-7);
}

TEST(StlWriter, AsciiRoundTripKeepsFloat32PositionsAndFaces) {
  const Mesh mesh = makeAwkwardGrid();
  test::TempDir dir;
  writeStl(dir / "a.stl", mesh, false);
  const std::string text = test::readFile(dir / "a.stl");
  EXPECT_EQ(text.rfind("solid ", 0), 0u);
  expectFloat32CornersOf(mesh, readStl(dir / "a.stl"));
}

TEST(StlWriter, RejectsPositionsThatDoNotFitFloat32) {
  test::TempDir dir;
  Mesh mesh = test::makeTetrahedron();
  mesh.positions[1].x = 1e300;
  expectError([&] { writeStl(dir / "big.stl", mesh); }, Status::InvalidInput, {"big.stl", "vertex 1", "float32"});
  mesh.positions[1].x = NAN;
  expectError([&] { writeStl(dir / "nan.stl", mesh, false); }, Status::InvalidInput, {"nan.stl", "vertex 1"});
  EXPECT_FALSE(std::filesystem::exists(dir / "big.stl"));
}

TEST(StlReader, ReadsSharedMeshes) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const ReadResult pig = readStl(data / "meshes/negative/cgal_pig.stl");  // binary
  EXPECT_EQ(pig.mesh.vertexCount(), 8642u);
  EXPECT_EQ(pig.mesh.faceCount(), 16848u);
  const ReadResult terrain = readStl(data / "meshes/disk/gmsh_terrain_stl_data.stl");  // ascii
  EXPECT_EQ(terrain.mesh.vertexCount(), 1813u);
  EXPECT_EQ(terrain.mesh.faceCount(), 3498u);
}
