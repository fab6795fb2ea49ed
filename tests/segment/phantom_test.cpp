#include "unfurl/segment/phantom.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "unfurl/core/error.hpp"

using namespace unfurl;
using namespace unfurl::segment;

namespace {

// Closed-form arc length of r = a + bθ from θ = 0.
double archimedeanArcLength(double a, double b, double theta) {
  const auto primitive = [b](double r) {
    const double q = std::sqrt(r * r + b * b);
    return (r * q + b * b * std::log(r + q)) / (2.0 * b);
  };
  return primitive(a + b * theta) - primitive(a);
}

SpiralSheetParams pureSpiral() {
  SpiralSheetParams p;
  p.waviness = 0.0;
  return p;
}

}  // namespace

TEST(SpiralSheet, ArcLengthMatchesClosedFormForPureArchimedeanSpiral) {
  const SpiralSheet sheet(pureSpiral());
  const auto& p = sheet.params();
  const double thetaMax = 2 * kPi * p.turns;
  const double b = (p.outerRadius - p.innerRadius) / thetaMax;
  EXPECT_NEAR(sheet.length(), archimedeanArcLength(p.innerRadius, b, thetaMax), 1e-9 * sheet.length());
  for (double s : {0.0, 1.0, 123.456, 1000.0, sheet.length() - 1e-3}) {
    const double theta = sheet.angleAt(s);
    EXPECT_NEAR(archimedeanArcLength(p.innerRadius, b, theta), s, 1e-9) << "s = " << s;
    EXPECT_NEAR(sheet.radiusAtAngle(theta), p.innerRadius + b * theta, 1e-12);
  }
}

TEST(SpiralSheet, WavySheetIsParameterizedByArcLength) {
  const SpiralSheet sheet(SpiralSheetParams{});
  // Chord of a short step equals the arc length up to the curvature term (ds²κ²/24).
  const double ds = 1e-3;
  for (double s = 5.0; s < sheet.length() - 5.0; s += 97.3) {
    const double chord = norm(sheet.point(s + ds, 0.0) - sheet.point(s, 0.0));
    EXPECT_NEAR(chord, ds, 1e-9) << "s = " << s;
  }
}

TEST(SpiralSheet, HeightMovesAlongZOnly) {
  const SpiralSheet sheet(SpiralSheetParams{});
  const Vec3d a = sheet.point(300.0, 0.0), b = sheet.point(300.0, 50.0);
  EXPECT_DOUBLE_EQ(b.x, a.x);
  EXPECT_DOUBLE_EQ(b.y, a.y);
  EXPECT_DOUBLE_EQ(b.z - a.z, 50.0);
  EXPECT_DOUBLE_EQ(a.z, sheet.params().center.z);
}

TEST(SpiralSheet, NormalIsUnitHorizontalPerpendicularAndPointsAwayFromTheAxis) {
  const SpiralSheet sheet(SpiralSheetParams{});
  const auto& c = sheet.params().center;
  for (double s = 1.0; s < sheet.length() - 1.0; s += 61.0) {
    const Vec3d n = sheet.normal(s);
    EXPECT_NEAR(norm(n), 1.0, 1e-12);
    EXPECT_EQ(n.z, 0.0);
    const Vec3d tangent = sheet.point(s + 1e-4, 0) - sheet.point(s - 1e-4, 0);
    EXPECT_NEAR(dot(n, normalized(tangent)), 0.0, 1e-6);
    const Vec3d p = sheet.point(s, 0);
    EXPECT_GT(dot(n, Vec3d{p.x - c.x, p.y - c.y, 0.0}), 0.0);
  }
}

TEST(SpiralSheet, NeighbouringWrapsKeepTheirDistance) {
  const SpiralSheet sheet(SpiralSheetParams{});
  const double spacing = sheet.wrapSpacing();
  const double wobble = sheet.params().waviness;
  for (double theta = 0.1; theta + 2 * kPi < 2 * kPi * sheet.params().turns; theta += 0.37) {
    const double gap = sheet.radiusAtAngle(theta + 2 * kPi) - sheet.radiusAtAngle(theta);
    EXPECT_GE(gap, spacing - 2 * wobble - 1e-9);
  }
}

TEST(SpiralSheet, IsDeterministicBySeed) {
  SpiralSheetParams p;
  const SpiralSheet a(p), b(p);
  p.seed = 2;
  const SpiralSheet c(p);
  EXPECT_EQ(a.point(777.0, 3.0), b.point(777.0, 3.0));
  EXPECT_NE(a.point(777.0, 3.0), c.point(777.0, 3.0));
}

TEST(SpiralSheet, RejectsInconsistentParameters) {
  SpiralSheetParams p;
  p.outerRadius = p.innerRadius;
  EXPECT_THROW(SpiralSheet{p}, InvalidInputError);
  p = SpiralSheetParams{};
  p.waviness = 100.0;
  EXPECT_THROW(SpiralSheet{p}, InvalidInputError);
  p = SpiralSheetParams{};
  p.turns = std::nan("");
  EXPECT_THROW(SpiralSheet{p}, InvalidInputError);
}

TEST(SheetMesh, GridQuadsArePlanarRectanglesWithSheetLengths) {
  const SpiralSheet sheet(SpiralSheetParams{});
  std::vector<Vec2d> gt;
  const Mesh mesh = makeSheetMesh(sheet, 100.0, 160.0, 0.0, 20.0, 31, 11, &gt);
  ASSERT_EQ(mesh.vertexCount(), 31u * 11u);
  ASSERT_EQ(mesh.faceCount(), 2u * 30u * 10u);
  ASSERT_EQ(gt.size(), mesh.vertexCount());
  EXPECT_EQ(gt[0], (Vec2d{100.0, 0.0}));
  EXPECT_EQ(gt.back(), (Vec2d{160.0, 20.0}));
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    const Face& t = mesh.faces[f];
    for (int e = 0; e < 3; ++e) {
      const auto a = t[e], b = t[(e + 1) % 3];
      const double len3 = norm(mesh.positions[a] - mesh.positions[b]);
      const double len2 = norm(gt[a] - gt[b]);
      // Chords of a curve of radius ≥ 40 over 2-voxel steps: relative error ≤ (2/40)²/24.
      EXPECT_NEAR(len3, len2, 2e-4 * len2);
    }
    // Faces are counter-clockwise seen from the recto: their normal agrees with the sheet normal.
    const Vec3d n = faceNormalVector(mesh, f);
    EXPECT_GT(dot(n, sheet.normal(gt[t[0]].x)), 0.0);
  }
}

TEST(PhantomSegments, OverlapAndCoverTheWholeSheet) {
  const SpiralSheet sheet(SpiralSheetParams{});
  PhantomSegmentOptions options;
  const auto segments = makePhantomSegments(sheet, options);
  ASSERT_GE(segments.size(), 3u);
  EXPECT_DOUBLE_EQ(segments.front().s0, 0.0);
  EXPECT_DOUBLE_EQ(segments.back().s1, sheet.length());
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const auto& s = segments[i];
    EXPECT_EQ(s.name, "segment_0" + std::to_string(i));
    EXPECT_EQ(s.mesh.vertexCount(), std::size_t(s.columns) * std::size_t(s.rows));
    EXPECT_EQ(s.sheetCoords.size(), s.mesh.vertexCount());
    EXPECT_LE((s.s1 - s.s0) / (s.columns - 1), options.edgeLength);
    if (i > 0) {
      EXPECT_NEAR(segments[i - 1].s1 - s.s0, options.overlap, 1e-9);
    }
  }
}

TEST(PhantomSegments, RejectOverlapWiderThanTheSegment) {
  const SpiralSheet sheet(SpiralSheetParams{});
  PhantomSegmentOptions options;
  options.overlap = options.segmentWidth;
  EXPECT_THROW(makePhantomSegments(sheet, options), InvalidInputError);
}

TEST(SheetMesh, BumpsMakeTheSheetDoublyCurvedAndFollowPoint) {
  SpiralSheetParams p;
  p.bumpAmplitude = 2.0;
  const SpiralSheet sheet(p);
  const Mesh mesh = makeSheetMesh(sheet, 0.0, 120.0, 0.0, 60.0, 61, 31);
  // Grid vertices equal point(s, h) exactly as the analytic sheet defines it.
  EXPECT_NEAR(norm(mesh.positions[5 * 61 + 7] - sheet.point(7 * 2.0, 5 * 2.0)), 0.0, 1e-12);
  // The angle sum at an interior vertex differs from 2π (Gaussian curvature), unlike the flat sheet.
  double worst = 0.0;
  for (std::size_t v = 62; v < mesh.vertexCount() - 62; ++v) {
    if (v % 61 == 0 || v % 61 == 60) continue;
    double sum = 0.0;
    for (const auto& t : mesh.faces) {
      for (int k = 0; k < 3; ++k) {
        if (t[k] != v) continue;
        const Vec3d a = mesh.positions[t[(k + 1) % 3]] - mesh.positions[v],
                    b = mesh.positions[t[(k + 2) % 3]] - mesh.positions[v];
        sum += std::atan2(norm(cross(a, b)), dot(a, b));
      }
    }
    worst = std::max(worst, std::abs(sum - 2 * kPi));
  }
  EXPECT_GT(worst, 1e-4);
  EXPECT_THROW(
      [] {
        SpiralSheetParams bad;
        bad.bumpAmplitude = 50.0;
        return SpiralSheet(bad);
      }(),
      InvalidInputError);
}
