#include "unfurl/phantom/sheet.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "unfurl/core/error.hpp"

using namespace unfurl;
using namespace unfurl::segment;
using namespace unfurl::phantom;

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

TEST(SpiralSheet, ArcLengthAtAngleInvertsAngleAt) {
  const SpiralSheet sheet(SpiralSheetParams{});
  EXPECT_EQ(sheet.arcLengthAtAngle(0.0), 0.0);
  EXPECT_DOUBLE_EQ(sheet.arcLengthAtAngle(sheet.maxAngle()), sheet.length());
  EXPECT_DOUBLE_EQ(sheet.maxAngle(), 2 * kPi * sheet.params().turns);
  for (double s = 0.5; s < sheet.length(); s += 77.7) {
    EXPECT_NEAR(sheet.arcLengthAtAngle(sheet.angleAt(s)), s, 1e-9) << "s = " << s;
  }
}

namespace {

// locate(point(s, h) + d · normal(s)) must give back (s, h, d) for points within a third of the
// wrap spacing, on both sides, over the whole sheet.
void expectLocateRoundTrips(const SpiralSheet& sheet) {
  const double reach = sheet.wrapSpacing() / 3.0;
  int checked = 0;
  for (double s = 0.25; s < sheet.length() - 0.25; s += 13.37) {
    for (double h : {-3.0, 0.0, 41.5, 117.25, sheet.params().height}) {
      for (double d : {-0.999 * reach, -5.5, -0.3, 0.0, 0.7, 3.0, 0.999 * reach}) {
        const Vec3d p = sheet.point(s, h) + sheet.normal(s) * d;
        const SheetLocation at = sheet.locate(p);
        ASSERT_NEAR(at.s, s, 1e-6) << "s = " << s << ", h = " << h << ", d = " << d;
        ASSERT_NEAR(at.h, h, 1e-6);
        ASSERT_NEAR(at.offset, d, 1e-6) << "s = " << s << ", h = " << h << ", d = " << d;
        ASSERT_EQ(at.beyond, 0.0);
        ASSERT_EQ(at.wrap, int(std::floor(sheet.angleAt(s) / (2 * kPi))));
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 5000);
}

}  // namespace

TEST(SheetLocate, RoundTripsSheetCoordinatesAndOffsetOnThePureSpiral) {
  expectLocateRoundTrips(SpiralSheet(pureSpiral()));
}

TEST(SheetLocate, RoundTripsSheetCoordinatesAndOffsetOnTheWavySheet) {
  // The default waviness (and twice it): the curve's radius of curvature stays above the reach of
  // wrapSpacing / 3, so the foot along the normal is the closest point. (Near the maximum
  // waviness of a quarter of the spacing, the wobble bends the curve more tightly than that and
  // a point 15 voxels off may be closer to another part of the same wrap.)
  for (double waviness : {1.5, 3.0}) {
    for (std::uint64_t seed : {1, 2, 3, 4}) {
      SpiralSheetParams p;
      p.seed = seed;
      p.waviness = waviness;
      expectLocateRoundTrips(SpiralSheet(p));
    }
  }
}

TEST(SheetLocate, PointsOutsideTheOutermostWrapBelongToIt) {
  const SpiralSheet sheet(SpiralSheetParams{});
  const auto& c = sheet.params().center;
  const int lastWrap = int(std::ceil(sheet.params().turns)) - 1;
  // Angles away from the outer end (at φ = 0), where the end point itself may be the closest.
  for (double phi = 1.0; phi < 2 * kPi - 0.5; phi += 0.41) {
    const double r = sheet.radiusAtAngle(sheet.maxAngle() - 2 * kPi + phi) + 20.0;
    const Vec3d p{c.x + r * std::cos(phi), c.y + r * std::sin(phi), c.z + 10.0};
    const SheetLocation at = sheet.locate(p);
    EXPECT_EQ(at.wrap, lastWrap) << "phi = " << phi;
    EXPECT_GT(at.offset, 0.0);
    EXPECT_EQ(at.beyond, 0.0);
    // The foot is a true closest point: p − point(s) is along the normal.
    const Vec3d foot = sheet.point(at.s, at.h);
    EXPECT_NEAR(norm(p - (foot + sheet.normal(at.s) * at.offset)), 0.0, 1e-6);
    // and no sampled point of the sheet is closer.
    for (double s = 0.0; s <= sheet.length(); s += 1.0) {
      ASSERT_GE(norm(sheet.point(s, at.h) - p), at.offset - 1e-6);
    }
  }
}

TEST(SheetLocate, PointsInsideTheInnermostWrapBelongToIt) {
  const SpiralSheet sheet(SpiralSheetParams{});
  const auto& c = sheet.params().center;
  for (double phi = 0.3; phi < 2 * kPi - 0.3; phi += 0.41) {
    const Vec3d p{c.x + 12.0 * std::cos(phi), c.y + 12.0 * std::sin(phi), c.z};
    const SheetLocation at = sheet.locate(p);
    EXPECT_EQ(at.wrap, 0) << "phi = " << phi;
    EXPECT_LT(at.offset, 0.0);
    double best = INFINITY;
    for (double s = 0.0; s <= sheet.length(); s += 0.25) best = std::min(best, norm(sheet.point(s, 0.0) - p));
    EXPECT_NEAR(std::hypot(at.offset, at.beyond), best, 1e-3) << "phi = " << phi;
  }
  // The axis itself: some point of the innermost wrap, on the verso side.
  const SheetLocation axis = sheet.locate(c);
  EXPECT_EQ(axis.wrap, 0);
  EXPECT_LT(axis.offset, -0.9 * sheet.params().innerRadius + sheet.params().waviness);
}

TEST(SheetLocate, PointsPastTheEndsReportHowFarBeyond) {
  const SpiralSheet sheet(SpiralSheetParams{});
  for (const double s : {0.0, sheet.length()}) {
    const Vec3d n = sheet.normal(s);
    const Vec3d t{-n.y, n.x, 0.0};  // the tangent: normal = tangent × z
    const double outward = s == 0.0 ? -1.0 : 1.0;
    const Vec3d p = sheet.point(s, 20.0) + t * (outward * 4.0) + n * 1.5;
    const SheetLocation at = sheet.locate(p);
    EXPECT_DOUBLE_EQ(at.s, s);
    EXPECT_NEAR(at.beyond, 4.0, 1e-6);
    EXPECT_NEAR(at.offset, 1.5, 1e-6);
    EXPECT_NEAR(at.h, 20.0, 1e-12);
  }
}

TEST(SheetLocate, BumpedSheetOffsetIsFromTheBumpedSurfaceToFirstOrder) {
  SpiralSheetParams p;
  p.bumpAmplitude = 2.0;
  p.bumpWavelength = 60.0;
  const SpiralSheet sheet(p);
  // Exact by construction: p = point(s, h) + offset · normal(s), point() carrying the bump.
  expectLocateRoundTrips(sheet);
  // Against the true closest point of the bumped surface (brute force on a 0.05-voxel grid around
  // the foot): the bumped surface tilts by at most α, tan α = 2πA/λ, so the distance lies in
  // [|d| cos α − κd²/2, |d|] with κ ≤ (2π/λ)² A the bump's curvature, and the closest point's (s, h)
  // moves by at most |d| sin α plus the grid step.
  const double k = 2 * kPi / p.bumpWavelength;
  const double alpha = std::atan(k * p.bumpAmplitude), kappa = k * k * p.bumpAmplitude;
  double worstRatio = 1.0;
  for (double s = 150.0; s < 1500.0; s += 97.0) {
    for (double h : {15.0, 52.0, 100.0}) {
      for (double d : {-4.0, -1.5, 1.0, 4.0}) {
        const Vec3d q = sheet.point(s, h) + sheet.normal(s) * d;
        const SheetLocation at = sheet.locate(q);
        double best = INFINITY, bestS = 0, bestH = 0;
        for (double ss = s - 3.0; ss <= s + 3.0; ss += 0.05) {
          // point(ss, hh) = point(ss, 0) + hh · z + bump(ss, hh) · normal(ss) (no bump at h = 0).
          const Vec3d base = sheet.point(ss, 0.0), n = sheet.normal(ss);
          for (double hh = h - 3.0; hh <= h + 3.0; hh += 0.05) {
            const double dist = norm(base + Vec3d{0.0, 0.0, hh} + n * sheet.bump(ss, hh) - q);
            if (dist < best) best = dist, bestS = ss, bestH = hh;
          }
        }
        const double ad = std::abs(at.offset);
        EXPECT_LE(best, ad + 1e-9);
        EXPECT_GE(best, ad * std::cos(alpha) - 0.5 * kappa * ad * ad - 1e-3) << "s " << s << " h " << h;
        EXPECT_LE(std::hypot(bestS - at.s, bestH - at.h), ad * std::sin(alpha) + 0.08);
        worstRatio = std::min(worstRatio, best / ad);
      }
    }
  }
  EXPECT_LT(worstRatio, 0.9999);  // the bumps do tilt the surface: the bound is not vacuous
}

TEST(SheetLocate, RejectsNonFinitePoints) {
  const SpiralSheet sheet(SpiralSheetParams{});
  EXPECT_THROW(sheet.locate({std::nan(""), 0.0, 0.0}), InvalidInputError);
  EXPECT_THROW(sheet.locate({0.0, INFINITY, 0.0}), InvalidInputError);
}
