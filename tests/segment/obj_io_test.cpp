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

/// Expects readObj of `text` (in bad.obj) to fail naming the file, `line` (when not 0) and `what`.
void expectInvalidObj(const std::string& text, std::size_t line, const std::string& what) {
  test::expectInvalidMeshText([](const auto& path) { readObj(path); }, "bad.obj", text, line, what);
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }
bool sameBits(Vec3d a, Vec3d b) { return sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z); }
bool sameBits(Vec2d a, Vec2d b) { return sameBits(a.x, b.x) && sameBits(a.y, b.y); }

ReadResult readText(const std::string& text) {
  test::TempDir dir;
  test::writeFile(dir / "m.obj", text);
  return readObj(dir / "m.obj");
}

/// A mesh with awkward doubles (random bits of precision, tiny, huge, negative zero), unit
/// normals and uvs.
Mesh makeAwkwardMesh() {
  Mesh mesh = test::makeGrid(5, 4, 0.1);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Vec3d& p : mesh.positions) p = {p.x + u(rng) * 1e-7, p.y * 3.3e5 + u(rng), u(rng) * 1e-300};
  mesh.positions[0] = {-0.0, 1.0 / 3.0, 1e300};
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    mesh.normals.push_back(normalized(Vec3d{u(rng), u(rng), u(rng) + 2.0}));
    mesh.uvs.push_back({u(rng), 0.1 * double(i)});
  }
  return mesh;
}

}  // namespace

TEST(ObjReader, ReadsTrianglesAndFanTriangulatesPolygons) {
  const ReadResult r = readText(
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
      "f 1 2 3\n"
      "f 2 5 6 3\n"      // quad → 2 triangles
      "f 1 2 5 6 4\n");  // pentagon → 3 triangles
  EXPECT_EQ(r.format, MeshFormat::Obj);
  ASSERT_EQ(r.mesh.vertexCount(), 6u);
  EXPECT_EQ(r.mesh.positions[4], (Vec3d{2, 0, 0}));
  const std::vector<Face> expected = {{0, 1, 2}, {1, 4, 5}, {1, 5, 2}, {0, 1, 4}, {0, 4, 5}, {0, 5, 3}};
  EXPECT_EQ(r.mesh.faces, expected);
  EXPECT_FALSE(r.mesh.hasUvs());
  EXPECT_FALSE(r.mesh.hasNormals());
  EXPECT_TRUE(r.warnings.empty());
}

TEST(ObjReader, ResolvesNegativeIndices) {
  const ReadResult r = readText(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
      "f -3 -2 -1\n"
      "v 1 1 0\n"
      "f -3 -1 -2\n"  // relative to the 4 vertices defined so far
      "f 2 -1 3\n");  // mixed absolute and relative
  const std::vector<Face> expected = {{0, 1, 2}, {1, 3, 2}, {1, 3, 2}};
  EXPECT_EQ(r.mesh.faces, expected);
}

TEST(ObjReader, ResolvesNegativeTextureAndNormalIndices) {
  const ReadResult r = readText(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 2\n"
      "f -3/-3/-1 -2/-2/-1 -1/-1/-1\n");
  ASSERT_TRUE(r.mesh.hasUvs());
  ASSERT_TRUE(r.mesh.hasNormals());
  EXPECT_EQ(r.mesh.uvs[1], (Vec2d{1, 0}));
  EXPECT_EQ(r.mesh.normals[2], (Vec3d{0, 0, 1}));
}

TEST(ObjReader, AcceptsEveryCornerForm) {
  const std::string v = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.25 0.5\nvt 1 0\nvt 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n";
  const ReadResult plain = readText(v + "f 1 2 3\n");
  EXPECT_FALSE(plain.mesh.hasUvs());
  EXPECT_FALSE(plain.mesh.hasNormals());

  const ReadResult withUv = readText(v + "f 1/1 2/2 3/3\n");
  ASSERT_TRUE(withUv.mesh.hasUvs());
  EXPECT_FALSE(withUv.mesh.hasNormals());
  EXPECT_EQ(withUv.mesh.uvs[0], (Vec2d{0.25, 0.5}));

  const ReadResult withNormal = readText(v + "f 1//1 2//2 3//3\n");
  EXPECT_FALSE(withNormal.mesh.hasUvs());
  ASSERT_TRUE(withNormal.mesh.hasNormals());
  EXPECT_EQ(withNormal.mesh.normals[1], (Vec3d{0, 0, 1}));

  const ReadResult both = readText(v + "f 1/1/1 2/2/2 3/3/3\n");
  ASSERT_TRUE(both.mesh.hasUvs());
  ASSERT_TRUE(both.mesh.hasNormals());
  EXPECT_EQ(both.mesh.uvs[2], (Vec2d{0, 1}));
  for (const ReadResult* r : {&plain, &withUv, &withNormal, &both}) {
    EXPECT_EQ(r->mesh.faces, (std::vector<Face>{{0, 1, 2}}));
    EXPECT_TRUE(r->warnings.empty());
  }
}

TEST(ObjReader, TextureCoordinateVDefaultsToZeroAndWIsIgnored) {
  const ReadResult r = readText("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5\nvt 1 2 3\nvt 4 5\nf 1/1 2/2 3/3\n");
  ASSERT_TRUE(r.mesh.hasUvs());
  EXPECT_EQ(r.mesh.uvs[0], (Vec2d{0.5, 0}));
  EXPECT_EQ(r.mesh.uvs[1], (Vec2d{1, 2}));
}

TEST(ObjReader, IgnoresVertexColoursAndHomogeneousW) {
  const ReadResult r = readText(
      "v 1 2 3 0.5\n"            // w
      "v 4 5 6 0.1 0.2 0.3\n"    // rgb
      "v 7 8 9 1 0.1 0.2 0.3\n"  // w rgb / rgba
      "f 1 2 3\n");
  ASSERT_EQ(r.mesh.vertexCount(), 3u);
  EXPECT_EQ(r.mesh.positions[0], (Vec3d{1, 2, 3}));
  EXPECT_EQ(r.mesh.positions[1], (Vec3d{4, 5, 6}));
  EXPECT_EQ(r.mesh.positions[2], (Vec3d{7, 8, 9}));
}

TEST(ObjReader, IgnoresGroupsMaterialsLinesPointsAndComments) {
  const ReadResult r = readText(
      "# a comment\n"
      "mtllib scene.mtl\n"
      "o object\n"
      "g group\n"
      "s 1\n"
      "usemtl stone\n"
      "v 0 0 0  # trailing comment\n"
      "v 1 0 0\n"
      "\n"
      "   \t\n"
      "v 0 1 0\n"
      "l 1 2\n"
      "p 3\n"
      "s off\n"
      "f 1 2 3 # another\n");
  EXPECT_EQ(r.mesh.vertexCount(), 3u);
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}}));
  EXPECT_TRUE(r.warnings.empty());
}

TEST(ObjReader, WarnsAboutUnknownKeywordsButReadsTheMesh) {
  const ReadResult r = readText("v 0 0 0\nv 1 0 0\nv 0 1 0\nfrobnicate 1 2\nf 1 2 3\nfrobnicate\n");
  EXPECT_EQ(r.mesh.faceCount(), 1u);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("2 lines"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("frobnicate"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("line 4"), std::string::npos) << r.warnings[0];
}

TEST(ObjReader, AllowsForwardReferences) {
  const ReadResult r = readText("f 1/1 2/2 3/3\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n");
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}}));
  ASSERT_TRUE(r.mesh.hasUvs());
  EXPECT_EQ(r.mesh.uvs[2], (Vec2d{0, 1}));
}

TEST(ObjReader, HandlesCrLfLineEndingsByteOrderMarkAndContinuationLines) {
  const ReadResult r = readText("\xEF\xBB\xBFv 0 0 0\r\nv 1 \\\r\n 0 0\r\nv 0 1 0\r\nf 1 2 \\\n3\r\n");
  ASSERT_EQ(r.mesh.vertexCount(), 3u);
  EXPECT_EQ(r.mesh.positions[1], (Vec3d{1, 0, 0}));
  EXPECT_EQ(r.mesh.faces, (std::vector<Face>{{0, 1, 2}}));
}

TEST(ObjReader, CommentsEndingInABackslashDoNotContinue) {
  const ReadResult r = readText("# exported from C:\\models\\\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_EQ(r.mesh.vertexCount(), 3u);
}

TEST(ObjReader, NormalizesNormals) {
  const ReadResult r = readText("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 5\nvn 3 4 0\nvn 0 0 0\nf 1//1 2//2 3//3\n");
  ASSERT_TRUE(r.mesh.hasNormals());
  EXPECT_EQ(r.mesh.normals[0], (Vec3d{0, 0, 1}));
  EXPECT_DOUBLE_EQ(r.mesh.normals[1].x, 0.6);
  EXPECT_DOUBLE_EQ(r.mesh.normals[1].y, 0.8);
  EXPECT_EQ(r.mesh.normals[2], (Vec3d{0, 0, 0}));  // a zero normal stays zero
}

TEST(ObjReader, AttachesUvsWhenDuplicateEntriesHoldTheSameValue) {
  // Vertex 1 is used with vt 1 and vt 4, which hold the same value: still one uv per vertex.
  const ReadResult r = readText(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 0 0\nvt 1 1\n"
      "f 1/1 2/2 3/3\nf 2/2 4/5 3/3\nf 1/4 2/2 4/5\n");
  ASSERT_TRUE(r.mesh.hasUvs());
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_EQ(r.mesh.uvs[3], (Vec2d{1, 1}));
}

TEST(ObjReader, DropsInconsistentUvsWithAWarningAndNeverSplitsVertices) {
  const ReadResult r = readText(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 0.5 0.5\nvn 0 0 1\n"
      "f 1/1/1 2/2/1 3/3/1\nf 2/4/1 4/2/1 3/3/1\n");  // vertex 2 with vt 2 and vt 4
  EXPECT_FALSE(r.mesh.hasUvs());
  ASSERT_TRUE(r.mesh.hasNormals());  // normals are consistent and stay
  EXPECT_EQ(r.mesh.vertexCount(), 4u);
  EXPECT_EQ(r.mesh.faceCount(), 2u);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("texture coordinates"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("vertex 2"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("line 11"), std::string::npos) << r.warnings[0];
}

TEST(ObjReader, DropsInconsistentNormalsWithAWarning) {
  const ReadResult r = readText("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 1 0 0\nf 1//1 2//1 3//1\nf 1//2 3//1 2//1\n");
  EXPECT_FALSE(r.mesh.hasNormals());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("normals"), std::string::npos) << r.warnings[0];
}

TEST(ObjReader, DropsUvsWhenSomeCornersHaveNone) {
  const ReadResult r = readText("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 2 4 3\n");
  EXPECT_FALSE(r.mesh.hasUvs());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("3 face corners have none"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("line 7"), std::string::npos) << r.warnings[0];
}

TEST(ObjReader, UnreferencedVerticesGetZeroAttributes) {
  const ReadResult r = readText("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nvt 1 1\nvn 0 1 0\nf 1/1/1 2/1/1 3/1/1\n");
  ASSERT_TRUE(r.mesh.hasUvs());
  ASSERT_EQ(r.mesh.uvs.size(), 4u);
  EXPECT_EQ(r.mesh.uvs[3], (Vec2d{0, 0}));
  EXPECT_EQ(r.mesh.normals[3], (Vec3d{0, 0, 0}));
  EXPECT_EQ(r.mesh.normals[0], (Vec3d{0, 1, 0}));
}

namespace {

/// Files readObj must refuse.
const test::InvalidMeshText kInvalidObj[] = {
    {"IndexZero", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4, "index 0"},
    {"FacesWithFewerThanThreeCorners", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "at least 3 corners, found 2"},
    {"OutOfRangeIndexNamingTheFaceLine", "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\nf 1 2 4\nv 1 1 1\nf 1 2 6\n", 7,
     "face references vertex 6, but the file has 4 vertices"},
    {"OutOfRangeTextureAndNormalIndices1", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n", 5,
     "face references texture coordinate 2, but the file has 1 texture coordinates"},
    {"OutOfRangeTextureAndNormalIndices2", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\n", 4,
     "face references normal 1, but the file has 0 normals"},
    {"RelativeIndexBeforeTheFirstVertex", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", 3, "relative vertex index -3"},
    {"MalformedNumbers1", "v 0 0 0\nv 1 0x1 0\nv 0 1 0\nf 1 2 3\n", 2, "malformed number '0x1'"},
    {"MalformedNumbers2", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 zero\nf 1 2 3\n", 4, "malformed number 'zero'"},
    {"MalformedNumbers3", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1e999\nf 1 2 3\n", 4, "malformed number"},
    {"MalformedFaceCorners1", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3x\n", 4, "malformed face corner '3x'"},
    {"MalformedFaceCorners2", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/ 2 3\n", 4, "malformed face corner '1/'"},
    {"MalformedFaceCorners3", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/ 2 3\n", 4, "malformed face corner"},
    {"MalformedFaceCorners4", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n", 4, "malformed face corner"},
    {"VerticesWithTooFewOrTooManyValues1", "v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 1,
     "vertex needs 3 coordinates, found 2"},
    {"VerticesWithTooFewOrTooManyValues2", "v 0 0 0 1 2 3 4 5\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 1,
     "too many values for a vertex"},
    {"VerticesWithTooFewOrTooManyValues3", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 1\nf 1 2 3\n", 4,
     "normal needs 3 values, found 2"},
    {"NanCoordinates", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", 2, "non-finite vertex coordinate"},
    {"InfiniteCoordinates1", "v 0 0 0\nv 1 0 0\nv -inf 1 0\nf 1 2 3\n", 3, "non-finite vertex coordinate"},
    {"InfiniteCoordinates2", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn inf 0 0\nf 1 2 3\n", 4, "non-finite normal"},
    {"NulBytes", "v 0 0 0\nv 1 0 0\nv 0 1\0 0\nf 1 2 3\n"s, 3, "byte 0x00 at column 6: not a text file"},
    {"FilesWithoutFaces", "# only vertices\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", 4, "without any face (3 vertices read)"},
};

class ObjReaderRejects : public testing::TestWithParam<test::InvalidMeshText> {};

}  // namespace

TEST_P(ObjReaderRejects, TheFileNamingTheLineAndTheProblem) {
  expectInvalidObj(GetParam().text, GetParam().line, GetParam().what);
}

INSTANTIATE_TEST_SUITE_P(Cases, ObjReaderRejects, testing::ValuesIn(kInvalidObj), test::caseName);

TEST(ObjReader, RejectsBinaryData) {
  std::string bytes = "v 0 0 0\n";
  for (int i = 0; i < 64; ++i) bytes += char(i * 7 % 32);
  expectInvalidObj(bytes + "\nf 1 2 3\n", 2, "not a text file");
}

TEST(ObjReader, RejectsEmptyFile) {
  test::TempDir dir;
  test::writeFile(dir / "empty.obj", "");
  expectError([&] { readObj(dir / "empty.obj"); }, Status::InvalidInput, {"empty.obj", "empty"});
}

TEST(ObjReader, MissingFileIsAnIoError) {
  test::TempDir dir;
  expectError([&] { readObj(dir / "nowhere.obj"); }, Status::Io, {"nowhere.obj"});
}

TEST(ObjReader, ReportsProgressAndCanBeCancelled) {
  test::TempDir dir;
  test::writeFile(dir / "m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  test::expectFromZeroToOne(test::fractionsThenCancel([&](const ReadOptions& o) { readObj(dir / "m.obj", o); }));
}

TEST(ObjWriter, RoundTripIsBitExact) {
  const Mesh mesh = makeAwkwardMesh();
  test::TempDir dir;
  writeObj(dir / "m.obj", mesh);
  const ReadResult r = readObj(dir / "m.obj");
  EXPECT_TRUE(r.warnings.empty());
  ASSERT_EQ(r.mesh.vertexCount(), mesh.vertexCount());
  ASSERT_TRUE(r.mesh.hasNormals());
  ASSERT_TRUE(r.mesh.hasUvs());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    EXPECT_TRUE(sameBits(r.mesh.positions[v], mesh.positions[v])) << "vertex " << v;
    EXPECT_TRUE(sameBits(r.mesh.normals[v], mesh.normals[v])) << "normal " << v;
    EXPECT_TRUE(sameBits(r.mesh.uvs[v], mesh.uvs[v])) << "uv " << v;
  }
  EXPECT_EQ(r.mesh.faces, mesh.faces);
}

TEST(ObjWriter, WritesTheCornerFormThatMatchesTheAttributes) {
  test::TempDir dir;
  Mesh mesh = test::makeTetrahedron();
  writeObj(dir / "plain.obj", mesh);
  EXPECT_NE(test::readFile(dir / "plain.obj").find("\nf 1 3 2\n"), std::string::npos);
  mesh.uvs.assign(4, Vec2d{0.5, 0.25});
  writeObj(dir / "uv.obj", mesh);
  EXPECT_NE(test::readFile(dir / "uv.obj").find("\nf 1/1 3/3 2/2\n"), std::string::npos);
  EXPECT_NE(test::readFile(dir / "uv.obj").find("\nvt 0.5 0.25\n"), std::string::npos);
  mesh.normals.assign(4, Vec3d{0, 0, 1});
  writeObj(dir / "both.obj", mesh);
  EXPECT_NE(test::readFile(dir / "both.obj").find("\nf 1/1/1 3/3/3 2/2/2\n"), std::string::npos);
  mesh.uvs.clear();
  writeObj(dir / "normal.obj", mesh);
  EXPECT_NE(test::readFile(dir / "normal.obj").find("\nf 1//1 3//3 2//2\n"), std::string::npos);
  ObjWriteOptions options;
  options.writeNormals = false;
  writeObj(dir / "skip.obj", mesh, options);
  const std::string skipped = test::readFile(dir / "skip.obj");
  EXPECT_EQ(skipped.find("vn"), std::string::npos);
  EXPECT_FALSE(readObj(dir / "skip.obj").mesh.hasNormals());
}

TEST(ObjWriter, WritesHeaderCommentsFirst) {
  test::TempDir dir;
  ObjWriteOptions options;
  options.headerComments = {"width 120.5 mm", "height 30 mm\nscale 1"};
  writeObj(dir / "m.obj", test::makeTetrahedron(), options);
  const std::string text = test::readFile(dir / "m.obj");
  EXPECT_EQ(text.rfind("# width 120.5 mm\n# height 30 mm\n# scale 1\nv ", 0), 0u) << text;
  EXPECT_EQ(readObj(dir / "m.obj").mesh.faceCount(), 4u);
}

TEST(ObjWriter, WritesAMaterialFileForATexture) {
  test::TempDir dir;
  ObjWriteOptions options;
  options.textureFile = "textures/page 1.png";
  Mesh mesh = test::makeGrid(2, 2);
  for (const Vec3d& p : mesh.positions) mesh.uvs.push_back({p.x / 2, p.y / 2});
  writeObj(dir / "flat.obj", mesh, options);
  const std::string obj = test::readFile(dir / "flat.obj");
  EXPECT_NE(obj.find("mtllib flat.mtl\n"), std::string::npos) << obj;
  const std::size_t usemtl = obj.find("\nusemtl ");
  ASSERT_NE(usemtl, std::string::npos);
  EXPECT_LT(usemtl, obj.find("\nf "));
  const std::string mtl = test::readFile(dir / "flat.mtl");
  EXPECT_NE(mtl.find("newmtl "), std::string::npos);
  EXPECT_NE(mtl.find("\nmap_Kd textures/page 1.png\n"), std::string::npos) << mtl;
  // The material name of usemtl is the one the .mtl defines.
  const std::string name = obj.substr(usemtl + 8, obj.find('\n', usemtl + 1) - usemtl - 8);
  EXPECT_NE(mtl.find("newmtl " + name + "\n"), std::string::npos);
  const ReadResult r = readObj(dir / "flat.obj");
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_EQ(r.mesh.uvs, mesh.uvs);
  // Nothing else (no temporaries) is left in the folder.
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 2u);
}

TEST(ObjWriter, RejectsNonFinitePositionsAndBadIndices) {
  test::TempDir dir;
  Mesh mesh = test::makeTetrahedron();
  mesh.positions[2].y = std::nan("");
  expectError([&] { writeObj(dir / "nan.obj", mesh); }, Status::InvalidInput, {"nan.obj", "vertex 2"});
  mesh = test::makeTetrahedron();
  mesh.faces[1][2] = 7;
  expectError([&] { writeObj(dir / "idx.obj", mesh); }, Status::InvalidInput, {"idx.obj", "face 1"});
  EXPECT_FALSE(std::filesystem::exists(dir / "nan.obj"));
  EXPECT_FALSE(std::filesystem::exists(dir / "idx.obj"));
}

TEST(ObjWriter, UnwritableFolderIsAnIoError) {
  test::TempDir dir;
  expectError([&] { writeObj(dir / "missing" / "m.obj", test::makeTetrahedron()); }, Status::Io, {"m.obj"});
}

TEST(ObjReader, ReadsSharedMeshes) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const ReadResult cat = readObj(data / "meshes/disk/gc_cat_head.obj");
  EXPECT_EQ(cat.mesh.vertexCount(), 131u);
  EXPECT_EQ(cat.mesh.faceCount(), 248u);
  const ReadResult camel = readObj(data / "meshes/disk/igl_camel_b.obj");
  EXPECT_EQ(camel.mesh.vertexCount(), 2032u);
  EXPECT_EQ(camel.mesh.faceCount(), 3576u);
  EXPECT_TRUE(camel.mesh.hasUvs());
  EXPECT_TRUE(camel.warnings.empty());
  // 224 quads in the file → 448 triangles over the same 280 vertices.
  const ReadResult moebius = readObj(data / "meshes/negative/gc_moebius.obj");
  EXPECT_EQ(moebius.mesh.vertexCount(), 280u);
  EXPECT_EQ(moebius.mesh.faceCount(), 448u);
}
