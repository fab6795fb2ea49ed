#include "unfurl/segment/overlap.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/phantom/sheet.hpp"

using namespace unfurl;
using namespace unfurl::segment;
using namespace unfurl::phantom;

namespace {

/// The faces of `mesh` whose centroid has x in [x0, x1], vertices renumbered in their order.
Mesh cutByX(const Mesh& mesh, double x0, double x1) {
  Mesh cut;
  std::vector<std::uint32_t> index(mesh.vertexCount(), UINT32_MAX);
  for (const Face& f : mesh.faces) {
    const double x = (mesh.positions[f[0]].x + mesh.positions[f[1]].x + mesh.positions[f[2]].x) / 3.0;
    if (x < x0 || x > x1) continue;
    Face g{};
    for (int k = 0; k < 3; ++k) {
      if (index[f[k]] == UINT32_MAX) {
        index[f[k]] = std::uint32_t(cut.positions.size());
        cut.positions.push_back(mesh.positions[f[k]]);
      }
      g[k] = index[f[k]];
    }
    cut.faces.push_back(g);
  }
  return cut;
}

Mesh translated(Mesh mesh, Vec3d by) {
  for (Vec3d& p : mesh.positions) p += by;
  return mesh;
}

/// Two segments cut from one 40 × 20 grid of unit squares: A = x ∈ [0, 24], B = x ∈ [16, 40];
/// they share the strip x ∈ [16, 24] (area 8 × 20 = 160), a third of each.
struct FlatPair {
  Mesh a, b;
  FlatPair() {
    const Mesh grid = test::makeGrid(40, 20, 1.0);
    a = cutByX(grid, 0.0, 24.0);
    b = cutByX(grid, 16.0, 40.0);
  }
  /// B moved by dz along the normal (+z).
  Mesh bRaisedBy(double dz) const { return translated(b, {0, 0, dz}); }
};
constexpr double kStripArea = 160.0;

/// Expects the overlap on either side to be the whole shared strip.
void expectTheSharedStrip(const OverlapResult& r) {
  EXPECT_NEAR(r.areaA, kStripArea, 1e-9);
  EXPECT_NEAR(r.areaB, kStripArea, 1e-9);
}

/// A patch of the cylinder of radius r around the axis x = 0, z = r (along y), rotated about
/// that axis by `rotation` (radians): it covers θ ∈ [rotation, rotation + angle].
Mesh rotatedCylinderPatch(int nu, int nv, double radius, double angle, double height, double rotation) {
  Mesh mesh = test::makeCylinderPatch(nu, nv, radius, angle, height);
  const double c = std::cos(rotation), s = std::sin(rotation);
  for (Vec3d& p : mesh.positions) {
    const double x = p.x, zc = p.z - radius;
    p = {x * c - zc * s, p.y, radius + x * s + zc * c};
  }
  return mesh;
}

void expectSameResult(const OverlapResult& x, const OverlapResult& y) {
  EXPECT_EQ(x.areaA, y.areaA);
  EXPECT_EQ(x.areaB, y.areaB);
  EXPECT_EQ(x.samplesA, y.samplesA);
  EXPECT_EQ(x.samplesB, y.samplesB);
  ASSERT_EQ(x.correspondences.size(), y.correspondences.size());
  for (std::size_t i = 0; i < x.correspondences.size(); ++i) {
    const Correspondence &c = x.correspondences[i], &d = y.correspondences[i];
    EXPECT_TRUE(c.pointA == d.pointA && c.pointB == d.pointB && c.faceA == d.faceA && c.faceB == d.faceB &&
                c.baryA == d.baryA && c.baryB == d.baryB && c.distance == d.distance && c.area == d.area)
        << "correspondence " << i;
  }
}

}  // namespace

TEST(Overlap, FlatPairCutFromOneGridOverlapsInExactlyTheSharedStrip) {
  const FlatPair pair;
  const OverlapResult r = findOverlap(pair.a, pair.b);
  ASSERT_TRUE(r.overlaps);
  // Unit squares split in two: faces of area 0.5 get one sample each at spacing 1.
  EXPECT_EQ(r.samplesA, pair.a.faceCount());
  EXPECT_EQ(r.samplesB, pair.b.faceCount());
  EXPECT_EQ(r.correspondences.size(), std::size_t(8 * 20 * 2));
  double sum = 0.0;
  for (const Correspondence& c : r.correspondences) {
    EXPECT_NEAR(c.distance, 0.0, 1e-12);
    EXPECT_NEAR(c.pointA.x, c.pointB.x, 1e-12);
    EXPECT_NEAR(c.pointA.y, c.pointB.y, 1e-12);
    EXPECT_NEAR(c.pointA.z, c.pointB.z, 1e-12);
    EXPECT_GT(c.pointA.x, 16.0);
    EXPECT_LT(c.pointA.x, 24.0);
    sum += c.area;
  }
  EXPECT_NEAR(sum, kStripArea, 1e-9);
  expectTheSharedStrip(r);
  EXPECT_NEAR(r.totalAreaA, 480.0, 1e-9);
  EXPECT_NEAR(r.fractionA, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(r.fractionB, 1.0 / 3.0, 1e-12);
}

TEST(Overlap, FinerSpacingGivesALatticeOfEqualSamplesPerFace) {
  const FlatPair pair;
  OverlapOptions options;
  options.spacing = 0.25;  // area 0.5: n = ⌈√0.5 / 0.25⌉ = 3 subdivisions, 9 samples of area 0.5 / 9
  const OverlapResult r = findOverlap(pair.a, pair.b, options);
  EXPECT_EQ(r.samplesA, 9 * pair.a.faceCount());
  EXPECT_EQ(r.correspondences.size(), std::size_t(9 * 8 * 20 * 2));
  for (const Correspondence& c : r.correspondences) {
    EXPECT_DOUBLE_EQ(c.area, 0.5 / 9.0);
    for (double w : c.baryA) EXPECT_GT(w, 0.0);
    EXPECT_NEAR(c.baryA[0] + c.baryA[1] + c.baryA[2], 1.0, 1e-15);
  }
  expectTheSharedStrip(r);
}

TEST(Overlap, PairOneVoxelApartAlongTheNormalStillOverlapsAtDistanceOne) {
  const FlatPair pair;
  const OverlapResult r = findOverlap(pair.a, pair.bRaisedBy(1));
  ASSERT_TRUE(r.overlaps);
  for (const Correspondence& c : r.correspondences) {
    EXPECT_NEAR(c.distance, 1.0, 1e-12);
    EXPECT_NEAR(c.pointB.x - c.pointA.x, 0.0, 1e-12);
    EXPECT_NEAR(c.pointB.z - c.pointA.z, 1.0, 1e-12);
  }
  expectTheSharedStrip(r);
}

TEST(Overlap, PairThreeVoxelsApartIsReportedAsNotOverlapping) {
  const FlatPair pair;
  const OverlapResult r = findOverlap(pair.a, pair.bRaisedBy(3));
  EXPECT_FALSE(r.overlaps);
  EXPECT_TRUE(r.correspondences.empty());
  EXPECT_EQ(r.areaA, 0.0);
  EXPECT_EQ(r.areaB, 0.0);
  EXPECT_EQ(r.fractionA, 0.0);
  EXPECT_EQ(r.fractionB, 0.0);
  EXPECT_EQ(r.samplesA, pair.a.faceCount());
  // A wider tolerance takes them in again.
  OverlapOptions wide;
  wide.tolerance = 3.5;
  EXPECT_NEAR(findOverlap(pair.a, pair.bRaisedBy(3), wide).areaA, kStripArea, 1e-9);
}

TEST(Overlap, CrossedPerpendicularPlanesHaveNoOverlapBecauseNormalsDisagree) {
  const Mesh a = test::makeGrid(20, 20, 1.0);  // z = 0
  Mesh b = test::makeGrid(20, 20, 1.0);
  for (Vec3d& p : b.positions) p = {10.0, p.y, p.x - 10.0};  // the plane x = 10, through a
  const OverlapResult r = findOverlap(a, b);
  EXPECT_FALSE(r.overlaps);
  EXPECT_EQ(r.areaA, 0.0);
  EXPECT_EQ(r.areaB, 0.0);
  // Without the normal test, the band of a within 2 voxels of the plane (x ∈ [8, 12]) would count.
  OverlapOptions anyNormal;
  anyNormal.maxNormalAngleDeg = 90.0;
  EXPECT_NEAR(findOverlap(a, b, anyNormal).areaA, 4.0 * 20.0, 1e-9);
}

TEST(Overlap, OppositelyOrientedSegmentsOverlapOnlyWhenOrientationIsIgnored) {
  const FlatPair pair;
  Mesh flipped = pair.b;
  for (Face& f : flipped.faces) std::swap(f[1], f[2]);
  EXPECT_NEAR(findOverlap(pair.a, flipped).areaA, kStripArea, 1e-9);
  OverlapOptions oriented;
  oriented.ignoreOrientation = false;
  EXPECT_FALSE(findOverlap(pair.a, flipped, oriented).overlaps);
  EXPECT_NEAR(findOverlap(pair.a, pair.b, oriented).areaA, kStripArea, 1e-9);
}

TEST(Overlap, CylinderPatchesOverlappingByTwentyDegreesHaveTheAnalyticArea) {
  // A covers θ ∈ [0°, 60°] in 2° columns, B θ ∈ [40°, 100°] in 2.5° columns: they share 20°.
  const double radius = 50.0, height = 20.0, degree = kPi / 180.0;
  const Mesh a = rotatedCylinderPatch(30, 10, radius, 60 * degree, height, 0.0);
  const Mesh b = rotatedCylinderPatch(24, 10, radius, 60 * degree, height, 40 * degree);
  const OverlapResult r = findOverlap(a, b);
  ASSERT_TRUE(r.overlaps);
  const double analytic = radius * 20 * degree * height;
  EXPECT_NEAR(r.areaA, analytic, 1e-3 * analytic);
  EXPECT_NEAR(r.areaB, analytic, 1e-3 * analytic);
  EXPECT_NEAR(r.fractionA, 1.0 / 3.0, 1e-3);
  EXPECT_NEAR(r.fractionB, 1.0 / 3.0, 1e-3);
  // Both are inscribed polygons of one circle: they differ by at most the larger sagitta.
  const double sagitta = radius * (1.0 - std::cos(1.25 * degree));
  for (const Correspondence& c : r.correspondences) {
    EXPECT_LE(c.distance, sagitta + 1e-12);
    const double theta = std::atan2(c.pointA.x, radius - c.pointA.z);
    EXPECT_GT(theta, 40 * degree);
    EXPECT_LT(theta, 60 * degree);
  }
}

TEST(Overlap, InterpolatedUvsOfTheFlatPairDifferByTheKnownOffset) {
  const FlatPair pair;
  std::vector<Vec2d> uvA, uvB;
  for (const Vec3d& p : pair.a.positions) uvA.push_back({p.x, p.y});
  for (const Vec3d& p : pair.b.positions) uvB.push_back({p.x - 16.0, p.y});  // B's own frame
  const OverlapResult r = findOverlap(pair.a, pair.bRaisedBy(0.5));
  ASSERT_EQ(r.correspondences.size(), std::size_t(320));
  for (const Correspondence& c : r.correspondences) {
    const Vec2d d = interpolateUv(pair.a, uvA, c.faceA, c.baryA) - interpolateUv(pair.b, uvB, c.faceB, c.baryB);
    EXPECT_NEAR(d.x, 16.0, 1e-9);
    EXPECT_NEAR(d.y, 0.0, 1e-9);
  }
}

TEST(Overlap, NeighbouringPhantomSegmentsOverlapByTheirOverlapWidthWithAgreeingSheetCoordinates) {
  SpiralSheetParams params;
  params.height = 60.0;
  const SpiralSheet sheet(params);
  PhantomSegmentOptions options;  // width 360, overlap 60, margins 8: 60 × 44 voxels shared
  const std::vector<PhantomSegment> segments = makePhantomSegments(sheet, options);
  ASSERT_GE(segments.size(), 3u);
  const double expected = options.overlap * (params.height - options.marginTop - options.marginBottom);
  // Every pair of neighbours; the last segment is shorter, so its grid does not match its neighbour's.
  for (std::size_t k = 0; k + 1 < segments.size(); ++k) {
    const PhantomSegment &a = segments[k], &b = segments[k + 1];
    const OverlapResult r = findOverlap(a.mesh, b.mesh);
    ASSERT_TRUE(r.overlaps) << a.name;
    EXPECT_NEAR(r.areaA, expected, 0.01 * expected) << a.name;
    EXPECT_NEAR(r.areaB, expected, 0.01 * expected) << a.name;
    double worst = 0.0;
    for (const Correspondence& c : r.correspondences) {
      const Vec2d sa = interpolateUv(a.mesh, a.sheetCoords, c.faceA, c.baryA);
      const Vec2d sb = interpolateUv(b.mesh, b.sheetCoords, c.faceB, c.baryB);
      worst = std::max(worst, norm(sa - sb));
      EXPECT_GT(sa.x, b.s0 - 0.05);
      EXPECT_LT(sa.x, a.s1 + 0.05);
    }
    EXPECT_LE(worst, 0.05) << a.name;
  }
  // Segments two apart share nothing (the wraps are far apart too).
  EXPECT_FALSE(findOverlap(segments[0].mesh, segments[2].mesh).overlaps);
}

TEST(Overlap, ResultIsTheSameForOneAndTwoThreads) {
  const double degree = kPi / 180.0;
  const Mesh a = rotatedCylinderPatch(60, 40, 50.0, 60 * degree, 40.0, 0.0);
  const Mesh b = rotatedCylinderPatch(48, 40, 50.0, 60 * degree, 40.0, 40 * degree);
  OverlapOptions options;
  options.spacing = 0.5;
  OverlapResult one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = findOverlap(a, b, options);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = findOverlap(a, b, options);
  }
  ASSERT_TRUE(one.overlaps);
  expectSameResult(one, two);
}

TEST(Overlap, ReportsStageOverlapAndCancelThrows) {
  const FlatPair pair;
  OverlapOptions options;
  int calls = 0;
  bool onlyOverlap = true;
  double last = -1.0;
  options.progress = Progress([&](double fraction, std::string_view stage) {
    ++calls;
    onlyOverlap = onlyOverlap && stage == "overlap";
    last = fraction;
    return true;
  });
  findOverlap(pair.a, pair.b, options);
  EXPECT_GT(calls, 2);
  EXPECT_TRUE(onlyOverlap);
  EXPECT_EQ(last, 1.0);

  for (int cancelAt : {1, 3}) {
    int seen = 0;
    options.progress = Progress([&](double, std::string_view) { return ++seen < cancelAt; });
    test::expectError([&] { findOverlap(pair.a, pair.b, options); }, Status::Cancelled, {});
  }
}

TEST(Overlap, InvalidMeshesAreRejectedNamingTheSegment) {
  const FlatPair pair;
  test::expectError([&] { findOverlap(pair.a, Mesh{}); }, Status::InvalidInput, {"segment B", "no faces"});
  Mesh badIndex = pair.a;
  badIndex.faces[3][1] = 100000;
  test::expectError([&] { findOverlap(badIndex, pair.b); }, Status::InvalidInput, {"segment A", "face 3"});
  Mesh nonFinite = pair.b;
  nonFinite.positions[nonFinite.faces[0][0]].y = NAN;
  test::expectError([&] { findOverlap(pair.a, nonFinite); }, Status::InvalidInput, {"segment B", "non-finite"});
  Mesh flat;
  flat.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.faces = {{0, 1, 2}};
  test::expectError([&] { findOverlap(flat, pair.b); }, Status::InvalidInput, {"segment A", "non-zero area"});
}

TEST(Overlap, BadOptionsAreRejected) {
  const FlatPair pair;
  const auto withOptions = [&](auto set) {
    OverlapOptions o;
    set(o);
    return [&pair, o] { findOverlap(pair.a, pair.b, o); };
  };
  test::expectError(withOptions([](OverlapOptions& o) { o.spacing = 0.0; }), Status::InvalidInput, {"spacing"});
  test::expectError(withOptions([](OverlapOptions& o) { o.spacing = NAN; }), Status::InvalidInput, {"spacing"});
  test::expectError(withOptions([](OverlapOptions& o) { o.tolerance = -1.0; }), Status::InvalidInput, {"tolerance"});
  test::expectError(withOptions([](OverlapOptions& o) { o.tolerance = INFINITY; }), Status::InvalidInput,
                    {"tolerance"});
  test::expectError(withOptions([](OverlapOptions& o) { o.maxNormalAngleDeg = 200.0; }), Status::InvalidInput,
                    {"angle"});
  // 1e-4 voxels on 1920 faces of area 0.5: 1920 × 7072² ≈ 9.6e10 samples, refused before any work.
  test::expectError(withOptions([](OverlapOptions& o) { o.spacing = 1e-4; }), Status::InvalidInput,
                    {"samples", "limit"});
}

TEST(Overlap, InterpolateUvChecksItsArguments) {
  const FlatPair pair;
  std::vector<Vec2d> uv(pair.a.vertexCount());
  for (std::size_t v = 0; v < uv.size(); ++v) uv[v] = {pair.a.positions[v].x, 2.0 * pair.a.positions[v].y};
  const Face& f = pair.a.faces[5];
  const Vec2d centre = interpolateUv(pair.a, uv, 5, {0.2, 0.3, 0.5});
  const Vec3d p = pair.a.positions[f[0]] * 0.2 + pair.a.positions[f[1]] * 0.3 + pair.a.positions[f[2]] * 0.5;
  EXPECT_NEAR(centre.x, p.x, 1e-12);
  EXPECT_NEAR(centre.y, 2.0 * p.y, 1e-12);
  test::expectError(
      [&] {
        interpolateUv(pair.a, std::vector<Vec2d>(3), 0, {1, 0, 0});
      },
      Status::InvalidInput, {"3 uvs"});
  test::expectError(
      [&] {
        interpolateUv(pair.a, uv, std::uint32_t(pair.a.faceCount()), {1, 0, 0});
      },
      Status::InvalidInput, {"face"});
}
