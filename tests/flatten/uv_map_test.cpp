#include "unfurl/flatten/uv_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/tifxyz.hpp"

namespace {

using unfurl::Vec2d, unfurl::Vec3d;
using unfurl::flatten::NormalizeOptions, unfurl::flatten::normalizeUvMap, unfurl::flatten::physicalUvs,
    unfurl::flatten::signedUvArea, unfurl::flatten::UvMap, unfurl::flatten::writeUvObj;
using unfurl::segment::Mesh;

constexpr double kWidth = 12.0, kHeight = 5.0;

/// A 12 × 5 rectangle grid in 3D (z = 0) and its exact development (x, y).
Mesh rectangle() { return unfurl::test::makeGrid(12, 5, 1.0); }

std::vector<Vec2d> development(const Mesh& mesh) {
  std::vector<Vec2d> uv;
  for (const Vec3d& p : mesh.positions) uv.push_back({p.x, p.y});
  return uv;
}

/// Mirror (u → −u), rotate by `angle`, scale by `scale`, then translate.
std::vector<Vec2d> distort(std::vector<Vec2d> uv, double angle, double scale, Vec2d shift) {
  const double c = std::cos(angle), s = std::sin(angle);
  for (Vec2d& p : uv) {
    const Vec2d m{-p.x, p.y};
    p = Vec2d{c * m.x - s * m.y, s * m.x + c * m.y} * scale + shift;
  }
  return uv;
}

double maxDifference(const std::vector<Vec2d>& a, const std::vector<Vec2d>& b) {
  double d = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, unfurl::norm(a[i] - b[i]));
  return d;
}

/// An OBJ of one triangle written to dir / name, and the mesh read back from it.
struct TriangleObj {
  std::filesystem::path path;
  Mesh mesh;
};

/// Writes `header` (comment lines), the triangle's `v` lines (by default the unit triangle), the
/// `vt` lines and the face "f 1/1 2/2 3/3" to dir / name and reads it.
TriangleObj writeTriangleObj(const unfurl::test::TempDir& dir, const std::string& name, const std::string& header,
                             const std::string& vt, const std::string& v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n") {
  const auto path = dir / name;
  unfurl::test::writeFile(path, header + v + vt + "f 1/1 2/2 3/3\n");
  return {path, unfurl::segment::readObj(path).mesh};
}

TEST(UvMap, SignedUvAreaIsPositiveForCounterClockwiseFaces) {
  const Mesh mesh = rectangle();
  const std::vector<Vec2d> uv = development(mesh);
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) EXPECT_DOUBLE_EQ(signedUvArea(mesh, uv, f), 0.5);
  std::vector<Vec2d> mirrored = uv;
  for (Vec2d& p : mirrored) p.x = -p.x;
  EXPECT_DOUBLE_EQ(signedUvArea(mesh, mirrored, 3), -0.5);
  EXPECT_THROW(signedUvArea(mesh, uv, mesh.faceCount()), unfurl::InvalidInputError);
}

TEST(UvMap, NormalizeRestoresARotatedMirroredScaledRectangle) {
  const Mesh mesh = rectangle();
  const std::vector<Vec2d> truth = development(mesh);
  const UvMap map = normalizeUvMap(mesh, distort(truth, 0.6, 0.37, {5.0, -3.0}));
  EXPECT_NEAR(map.scale, 1.0 / 0.37, 1e-12);
  EXPECT_NEAR(map.min.x, 0.0, 1e-12);
  EXPECT_NEAR(map.min.y, 0.0, 1e-12);
  EXPECT_NEAR(map.max.x, kWidth, 1e-9);
  EXPECT_NEAR(map.max.y, kHeight, 1e-9);
  // Axis-aligned and of the right size, not mirrored: the rectangle itself or turned by 180°
  // (a principal axis has no preferred direction).
  std::vector<Vec2d> turned = truth;
  for (Vec2d& p : turned) p = Vec2d{kWidth, kHeight} - p;
  const double d = std::min(maxDifference(map.uv, truth), maxDifference(map.uv, turned));
  EXPECT_LT(d, 1e-9);
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) EXPECT_GT(signedUvArea(mesh, map.uv, f), 0.0);
  // After un-mirroring, the input was turned by −0.6: the alignment turns it back (mod π).
  const double r = std::remainder(map.rotation - 0.6, unfurl::kPi);
  EXPECT_NEAR(r, 0.0, 1e-9) << map.rotation;
}

TEST(UvMap, NormalizationStepsCanBeSwitchedOff) {
  const Mesh mesh = rectangle();
  const std::vector<Vec2d> input = distort(development(mesh), 0.6, 0.37, {5.0, -3.0});
  NormalizeOptions none;
  none.scaleToArea = false;
  none.preserveOrientation = false;
  none.alignMainAxis = false;
  none.moveToOrigin = false;
  const UvMap same = normalizeUvMap(mesh, input, none);
  EXPECT_EQ(same.uv, input);
  EXPECT_EQ(same.scale, 1.0);
  EXPECT_EQ(same.rotation, 0.0);
  EXPECT_LT(signedUvArea(mesh, same.uv, 0), 0.0);  // still mirrored

  NormalizeOptions scaleOnly = none;
  scaleOnly.scaleToArea = true;
  const UvMap scaled = normalizeUvMap(mesh, input, scaleOnly);
  double area = 0.0;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) area += std::abs(signedUvArea(mesh, scaled.uv, f));
  EXPECT_NEAR(area, kWidth * kHeight, 1e-9);

  NormalizeOptions placeOnly = none;
  placeOnly.moveToOrigin = true;
  const UvMap placed = normalizeUvMap(mesh, input, placeOnly);
  EXPECT_EQ(placed.min.x, 0.0);
  EXPECT_EQ(placed.min.y, 0.0);
  EXPECT_GT(placed.max.x, 0.0);
}

TEST(UvMap, NormalizeRejectsBadUvs) {
  const Mesh mesh = rectangle();
  EXPECT_THROW(normalizeUvMap(mesh, std::vector<Vec2d>(3)), unfurl::InvalidInputError);
  EXPECT_THROW(normalizeUvMap(mesh, std::vector<Vec2d>(mesh.vertexCount(), Vec2d{1.0, 2.0})),
               unfurl::InvalidInputError);
  std::vector<Vec2d> nonFinite = development(mesh);
  nonFinite[7].y = std::nan("");
  try {
    normalizeUvMap(mesh, nonFinite);
    FAIL() << "expected InvalidInputError";
  } catch (const unfurl::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("vertex 7"), std::string::npos) << e.what();
  }
}

TEST(UvMap, WriteUvObjThenPhysicalUvsRoundTripsExactly) {
  unfurl::test::TempDir dir;
  const Mesh mesh = rectangle();
  // A map that is not at the origin and not axis-aligned, with awkward numbers.
  const std::vector<Vec2d> uv = distort(development(mesh), 0.3, 1.0 / 3.0, {0.1, 7.7});
  NormalizeOptions keep;
  keep.alignMainAxis = false;
  keep.moveToOrigin = false;
  keep.preserveOrientation = false;
  const UvMap map = normalizeUvMap(mesh, uv, keep);
  const auto path = dir / "flat.obj";
  writeUvObj(path, mesh, map);

  const unfurl::segment::ReadResult read = unfurl::segment::readObj(path);
  ASSERT_TRUE(read.mesh.hasUvs());
  double lo = INFINITY, hi = -INFINITY, uMax = 0.0, vMax = 0.0;
  for (const Vec2d& t : read.mesh.uvs) {
    lo = std::min({lo, t.x, t.y});
    hi = std::max({hi, t.x, t.y});
    uMax = std::max(uMax, t.x);
    vMax = std::max(vMax, t.y);
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 1.0);
  EXPECT_EQ(std::max(uMax, vMax), 1.0);  // the larger extent becomes exactly 1

  const std::vector<Vec2d> back = physicalUvs(path, read.mesh);
  ASSERT_EQ(back.size(), map.uv.size());
  EXPECT_LT(maxDifference(back, map.uv), 1e-12);
  // Positions and faces survive too.
  EXPECT_EQ(read.mesh.positions, mesh.positions);
  EXPECT_EQ(read.mesh.faces, mesh.faces);
}

TEST(UvMap, WriteUvObjPutsThePhysicalSizeInTheHeader) {
  unfurl::test::TempDir dir;
  const Mesh mesh = rectangle();
  const UvMap map = normalizeUvMap(mesh, distort(development(mesh), 0.2, 2.0, {1.0, 1.0}));
  unfurl::flatten::UvObjOptions options;
  options.headerComments = {"segment: test"};
  options.textureFile = "texture.tif";
  writeUvObj(dir / "flat.obj", mesh, map, options);
  const std::string text = unfurl::test::readFile(dir / "flat.obj");
  const std::string w = std::to_string(map.max.x - map.min.x);
  EXPECT_NE(text.find("# physical size: width "), std::string::npos) << text.substr(0, 400);
  EXPECT_NE(text.find("# uv normalization: origin 0 0 extent "), std::string::npos) << text.substr(0, 400);
  EXPECT_NE(text.find("# segment: test"), std::string::npos);
  EXPECT_NE(text.find("mtllib flat.mtl"), std::string::npos);
  EXPECT_NE(unfurl::test::readFile(dir / "flat.mtl").find("texture.tif"), std::string::npos);
}

TEST(UvMap, SidecarJsonHasSizeScaleRotationAndTheExtraKeys) {
  unfurl::test::TempDir dir;
  const Mesh mesh = rectangle();
  const UvMap map = normalizeUvMap(mesh, distort(development(mesh), 0.6, 0.37, {5.0, -3.0}));
  writeUvObj(dir / "flat.obj", mesh, map, {}, R"({"method": "lscm", "L2": 1.0001, "width": -1})");
  const nlohmann::json j = nlohmann::json::parse(unfurl::test::readFile(dir / "flat.obj.json"));
  EXPECT_NEAR(j.at("width").get<double>(), kWidth, 1e-9);  // ours win over the extra "width"
  EXPECT_NEAR(j.at("height").get<double>(), kHeight, 1e-9);
  EXPECT_EQ(j.at("scale").get<double>(), map.scale);
  EXPECT_EQ(j.at("rotation").get<double>(), map.rotation);
  EXPECT_EQ(j.at("method").get<std::string>(), "lscm");
  EXPECT_EQ(j.at("L2").get<double>(), 1.0001);
  EXPECT_EQ(j.at("obj").get<std::string>(), "flat.obj");
}

TEST(UvMap, BadExtraJsonFailsBeforeWritingAnything) {
  unfurl::test::TempDir dir;
  const Mesh mesh = rectangle();
  const UvMap map = normalizeUvMap(mesh, development(mesh));
  EXPECT_THROW(writeUvObj(dir / "a.obj", mesh, map, {}, "{not json"), unfurl::InvalidInputError);
  EXPECT_THROW(writeUvObj(dir / "a.obj", mesh, map, {}, "[1, 2]"), unfurl::InvalidInputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "a.obj"));
  EXPECT_FALSE(std::filesystem::exists(dir / "a.obj.json"));
  UvMap wrongSize = map;
  wrongSize.uv.pop_back();
  EXPECT_THROW(writeUvObj(dir / "a.obj", mesh, wrongSize), unfurl::InvalidInputError);
  try {
    writeUvObj(dir / "missing" / "a.obj", mesh, map);
    FAIL() << "expected IoError";
  } catch (const unfurl::IoError& e) {
    EXPECT_EQ(e.status(), unfurl::Status::Io);
  }
}

// Normalized vt ([0, 1], as Volume Cartographer writes them) carry no size: scaled so the uv area
// equals the 3D area, with a warning, never a 1 x 1 voxel map.
TEST(UvMap, PhysicalUvsOfNormalizedVtWithoutHeaderTakeTheSurfaceArea) {
  unfurl::test::TempDir dir;
  const auto [path, mesh] = writeTriangleObj(dir, "vc.obj", "# made by hand\n",
                                             "vt 0.25 0.5\nvt 0.75 0.5\nvt 0.25 1\n",  // 0.125 uv units²
                                             "v 0 0 0\nv 40 0 0\nv 0 40 0\n");         // 800 voxels²
  std::vector<std::string> warnings;
  const std::vector<Vec2d> uv = physicalUvs(path, mesh, &warnings);
  ASSERT_EQ(uv.size(), 3u);
  EXPECT_NEAR(uv[1].x - uv[0].x, 40.0, 1e-9);  // factor sqrt(800 / 0.125) = 80
  EXPECT_NEAR(uv[2].y - uv[0].y, 40.0, 1e-9);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("vc.obj"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("[0, 1]"), std::string::npos) << warnings[0];
}

TEST(UvMap, PhysicalUvsOfAnOrdinaryObjAreItsVt) {
  unfurl::test::TempDir dir;
  const auto [path, mesh] =
      writeTriangleObj(dir, "plain.obj", "# made by hand\n", "vt 0.25 0.5\nvt 1.75 0.5\nvt 0.25 2\n");
  ASSERT_TRUE(mesh.hasUvs());
  const std::vector<Vec2d> uv = physicalUvs(path, mesh);
  EXPECT_EQ(uv, mesh.uvs);  // beyond [0, 1]: already in voxels

  Mesh noUvs = mesh;
  noUvs.uvs.clear();
  try {
    physicalUvs(path, noUvs);
    FAIL() << "expected InvalidInputError";
  } catch (const unfurl::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("plain.obj"), std::string::npos) << e.what();
  }
  EXPECT_THROW(physicalUvs(dir / "absent.obj", mesh), unfurl::IoError);
}

// A tifxyz folder (no OBJ header to read) keeps its grid uvs: (col / scale, row / scale) in voxels.
TEST(UvMap, PhysicalUvsOfATifxyzFolderAreItsGridUvs) {
  unfurl::test::TempDir dir;
  unfurl::segment::TifxyzGrid grid;
  grid.width = 4;
  grid.height = 3;
  grid.scale = {0.5, 0.5};
  for (int r = 0; r < grid.height; ++r)
    for (int c = 0; c < grid.width; ++c) grid.points.push_back({2.0 * c, 2.0 * r, 5.0});
  grid.valid.assign(grid.points.size(), 1);
  unfurl::segment::writeTifxyz(dir / "surface", grid);
  const Mesh mesh = unfurl::segment::readTifxyz(dir / "surface").mesh;
  ASSERT_TRUE(mesh.hasUvs());
  const std::vector<Vec2d> uv = physicalUvs(dir / "surface", mesh);
  EXPECT_EQ(uv, mesh.uvs);
  EXPECT_EQ(uv.back().x - uv.front().x, 6.0);  // 3 columns of 2 voxels
}

TEST(UvMap, MalformedNormalizationCommentNamesTheFileAndLine) {
  unfurl::test::TempDir dir;
  const auto [path, mesh] = writeTriangleObj(
      dir, "bad.obj", "# unfurl uv map\n# uv normalization: origin 0 zero extent 5\n", "vt 0 0\nvt 1 0\nvt 0 1\n");
  try {
    physicalUvs(path, mesh);
    FAIL() << "expected InvalidInputError";
  } catch (const unfurl::InvalidInputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.obj"), std::string::npos) << what;
    EXPECT_NE(what.find("line 2"), std::string::npos) << what;
  }
}

}  // namespace

namespace unfurl::flatten {
namespace {

TEST(UvMapUp, TurnsTheUpDirectionOntoPlusV) {
  // A vertical sheet (x, z) whose uv come rotated by 2 rad and shifted: with up = +z the map is
  // turned so v grows with z (text upright), at the same scale.
  segment::Mesh mesh = test::makeGrid(12, 7, 1.0);
  std::vector<Vec2d> uv;
  for (Vec3d& p : mesh.positions) {
    p = {p.x, 3.0, p.y};
    const double c = std::cos(2.0), s = std::sin(2.0);
    uv.push_back({5.0 + c * p.x - s * p.z, -2.0 + s * p.x + c * p.z});
  }
  NormalizeOptions options;
  options.up = {0.0, 0.0, 1.0};
  const UvMap map = normalizeUvMap(mesh, uv, options);
  for (std::size_t i = 0; i < mesh.vertexCount(); ++i) {
    EXPECT_NEAR(map.uv[i].y - map.uv[0].y, mesh.positions[i].z - mesh.positions[0].z, 1e-9);
    EXPECT_NEAR(map.uv[i].x - map.uv[0].x, mesh.positions[i].x - mesh.positions[0].x, 1e-9);  // no mirror
  }
  // Without up: the main axis (x, 12 long) is horizontal, whichever way.
  const UvMap plain = normalizeUvMap(mesh, uv);
  EXPECT_NEAR(plain.max.x - plain.min.x, 12.0, 1e-9);
}

TEST(OrientUvMap, NamesRoundTripAndMisspellingsAreRefused) {
  for (const char* name : {"+x", "-x", "+y", "-y", "+z", "-z", "none"})
    EXPECT_STREQ(upAxisName(parseUpAxis(name)), name);
  for (const char* name : {"none", "h", "v"}) EXPECT_STREQ(imageFlipName(parseImageFlip(name)), name);
  EXPECT_THROW(parseUpAxis("z"), InvalidInputError);
  EXPECT_THROW(parseUpAxis("+Z"), InvalidInputError);
  EXPECT_THROW(parseImageFlip("horizontal"), InvalidInputError);
  EXPECT_EQ(upVector(UpAxis::NegZ), (Vec3d{0.0, 0.0, -1.0}));
  EXPECT_EQ(upVector(UpAxis::None), Vec3d{});
}

TEST(OrientUvMap, DefaultMirrorsForTheViewingSideTurnsMinusZUpAndKeepsTheNormals) {
  // The sheet y = 3 over x ∈ [0, 12], z ∈ [0, 7], uv = (x, z): counter-clockwise, normal −y.
  segment::Mesh mesh = test::makeGrid(12, 7, 1.0);
  UvMap map;
  for (Vec3d& p : mesh.positions) {
    p = {p.x, 3.0, p.y};
    map.uv.push_back({p.x, p.z});
  }
  segment::Mesh original = mesh;
  const OrientResult r = orientUvMap(mesh, map);
  EXPECT_TRUE(r.upApplied);
  EXPECT_TRUE(r.mirrored);
  EXPECT_NEAR(r.upGradient, 1.0, 1e-12);
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    EXPECT_GT(signedUvArea(mesh, map.uv, f), 0.0);  // the faces were reversed with the mirror
    EXPECT_EQ(mesh.faces[f][0], original.faces[f][0]);
    EXPECT_EQ(mesh.faces[f][1], original.faces[f][2]);
  }
  ASSERT_TRUE(mesh.hasNormals());  // the sampling normals stay the original winding's: −y
  for (const Vec3d& n : mesh.normals) EXPECT_NEAR(n.y, -1.0, 1e-9);
  for (std::size_t i = 0; i < mesh.vertexCount(); ++i) {
    EXPECT_NEAR(map.uv[i].y, 7.0 - mesh.positions[i].z, 1e-9);  // −z up: z = 0 on the top row
    EXPECT_NEAR(map.uv[i].x, mesh.positions[i].x, 1e-9);        // and +x still to the right
  }
  EXPECT_NEAR(map.min.x, 0.0, 0.0);
  EXPECT_NEAR(map.max.x, 12.0, 1e-9);
  EXPECT_NEAR(map.max.y, 7.0, 1e-9);

  // --up +y on this sheet: y never changes, the frame is kept and the result says so.
  segment::Mesh flat = original;
  UvMap same;
  for (const Vec3d& p : flat.positions) same.uv.push_back({p.x, p.z});
  OrientOptions o;
  o.up = UpAxis::PosY;
  o.lookAlongNormal = false;
  const OrientResult kept = orientUvMap(flat, same, o);
  EXPECT_FALSE(kept.upApplied);
  EXPECT_FALSE(kept.mirrored);
  EXPECT_EQ(kept.rotation, 0.0);
  EXPECT_FALSE(flat.hasNormals());  // nothing mirrored: nothing to keep

  // --flip-normals: the normals turn over and the view with them (no net mirror with the default side).
  segment::Mesh back = original;
  UvMap turned;
  for (const Vec3d& p : back.positions) turned.uv.push_back({p.x, p.z});
  OrientOptions f;
  f.flipNormals = true;
  const OrientResult fr = orientUvMap(back, turned, f);
  EXPECT_FALSE(fr.mirrored);
  for (const Vec3d& n : back.normals) EXPECT_NEAR(n.y, 1.0, 1e-9);
  for (std::size_t i = 0; i < back.vertexCount(); ++i) {
    EXPECT_NEAR(turned.uv[i].y, 7.0 - back.positions[i].z, 1e-9);
    EXPECT_NEAR(turned.uv[i].x, 12.0 - back.positions[i].x, 1e-9);  // seen from +y: +x to the left
  }
}

}  // namespace
}  // namespace unfurl::flatten
