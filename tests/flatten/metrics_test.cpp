#include "unfurl/flatten/metrics.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::flatten {
namespace {

constexpr double kTol = 1e-12;
constexpr double kDeg = 180.0 / kPi;

std::vector<Vec2d> identityUv(const segment::Mesh& mesh, double factor = 1.0) {
  std::vector<Vec2d> uv;
  for (const Vec3d& p : mesh.positions) uv.push_back({p.x * factor, p.y * factor});
  return uv;
}

/// One unit square in z = 0: faces (0, 1, 2) and (0, 2, 3).
segment::Mesh unitSquare() {
  segment::Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

segment::Mesh rightTriangle() {
  segment::Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.faces = {{0, 1, 2}};
  return mesh;
}

void expectNoNan(const DistortionMetrics& m) {
  for (const double v : {m.scale, m.l2, m.linf, m.fDeg, m.fAbf, m.e, m.angleErrorMeanDeg, m.angleErrorMaxDeg,
                         m.areaRatioP1, m.areaRatioP50, m.areaRatioP99}) {
    EXPECT_FALSE(std::isnan(v));
  }
  for (const auto* values : {&m.faceL2, &m.faceLinf, &m.faceAreaError, &m.faceAngleErrorDeg, &m.faceAreaRatio}) {
    for (const double v : *values) EXPECT_FALSE(std::isnan(v));
  }
}

void expectIdeal(const DistortionMetrics& m) {
  EXPECT_NEAR(m.l2, 1.0, kTol);
  EXPECT_NEAR(m.linf, 1.0, kTol);
  EXPECT_NEAR(m.fDeg, 0.0, kTol);
  EXPECT_NEAR(m.fAbf, 0.0, kTol);
  EXPECT_NEAR(m.e, 0.0, kTol);
  EXPECT_NEAR(m.angleErrorMeanDeg, 0.0, kTol);
  EXPECT_NEAR(m.angleErrorMaxDeg, 0.0, kTol);
  EXPECT_NEAR(m.areaRatioP1, 1.0, kTol);
  EXPECT_NEAR(m.areaRatioP50, 1.0, kTol);
  EXPECT_NEAR(m.areaRatioP99, 1.0, kTol);
  EXPECT_EQ(m.flips, 0u);
  EXPECT_EQ(m.degenerate, 0u);
  for (std::size_t f = 0; f < m.faceL2.size(); ++f) {
    EXPECT_NEAR(m.faceL2[f], 1.0, kTol);
    EXPECT_NEAR(m.faceLinf[f], 1.0, kTol);
    EXPECT_NEAR(m.faceAreaError[f], 0.0, kTol);
    EXPECT_NEAR(m.faceAngleErrorDeg[f], 0.0, kTol);
    EXPECT_NEAR(m.faceAreaRatio[f], 1.0, kTol);
  }
}

TEST(StretchSingularValues, TwiceAsWideTriangleHalvesTheStretchAlongU) {
  // S maps 2D → 3D: the 2D triangle is twice as wide as the 3D one, so ∂S/∂u = 1/2, ∂S/∂v = 1.
  double big = 0, small = 0;
  stretchSingularValues({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0}, {2, 0}, {0, 1}, big, small);
  EXPECT_NEAR(big, 1.0, kTol);
  EXPECT_NEAR(small, 0.5, kTol);
}

TEST(StretchSingularValues, InvariantUnderRotationAndTranslationIn3D) {
  const double c = std::cos(0.7), s = std::sin(0.7);
  const auto rotate = [&](Vec3d p) { return Vec3d{c * p.x - s * p.z + 5, p.y - 2, s * p.x + c * p.z + 1}; };
  double big = 0, small = 0;
  stretchSingularValues(rotate({0, 0, 0}), rotate({1, 0, 0}), rotate({0, 1, 0}), {0, 0}, {2, 0}, {0, 1}, big, small);
  EXPECT_NEAR(big, 1.0, kTol);
  EXPECT_NEAR(small, 0.5, kTol);
}

TEST(StretchSingularValues, ShearGivesTheClosedFormEigenvalues) {
  // 2D (0,0),(1,1),(0,3) → 3D (0,0),(1,1),(0,1): J = [[1, 0], [2/3, 1/3]].
  double big = 0, small = 0;
  stretchSingularValues({0, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0}, {1, 1}, {0, 3}, big, small);
  EXPECT_NEAR(big * big, (7.0 + 2.0 * std::sqrt(10.0)) / 9.0, kTol);
  EXPECT_NEAR(big * small, 1.0 / 3.0, kTol);  // |det J|
}

TEST(StretchSingularValues, DegenerateTriangleIsInfinite) {
  double big = 0, small = 0;
  stretchSingularValues({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0}, {1, 1}, {2, 2}, big, small);
  EXPECT_EQ(big, std::numeric_limits<double>::infinity());
  EXPECT_EQ(small, std::numeric_limits<double>::infinity());
}

TEST(ComputeMetrics, IdentityMapOfPlanarGridIsIdeal) {
  const segment::Mesh mesh = test::makeGrid(6, 4, 0.5);
  const DistortionMetrics m = computeMetrics(mesh, identityUv(mesh));
  EXPECT_NEAR(m.scale, 1.0, kTol);
  expectIdeal(m);
  EXPECT_EQ(m.faceL2.size(), mesh.faceCount());
}

TEST(ComputeMetrics, ScaledIdentityIsNormalizedBack) {
  const segment::Mesh mesh = test::makeGrid(5, 5);
  const DistortionMetrics m = computeMetrics(mesh, identityUv(mesh, 3.0));
  EXPECT_NEAR(m.scale, 1.0 / 3.0, kTol);
  expectIdeal(m);
}

TEST(ComputeMetrics, TriangleTwiceAsWideByHand) {
  // uv = (2x, y): A2 = 1, A3 = 1/2 → scale = 1/√2; after scaling ∂S/∂u = 1/√2, ∂S/∂v = √2.
  const segment::Mesh mesh = rightTriangle();
  const DistortionMetrics m = computeMetrics(mesh, {{0, 0}, {2, 0}, {0, 1}});
  EXPECT_NEAR(m.scale, 1.0 / std::sqrt(2.0), kTol);
  EXPECT_NEAR(m.faceLinf[0], std::sqrt(2.0), kTol);
  EXPECT_NEAR(m.faceL2[0], std::sqrt((2.0 + 0.5) / 2.0), kTol);
  EXPECT_NEAR(m.l2, std::sqrt(1.25), kTol);
  EXPECT_NEAR(m.linf, std::sqrt(2.0), kTol);
  EXPECT_NEAR(m.e, 0.0, kTol);
  EXPECT_NEAR(m.faceAreaRatio[0], 1.0, kTol);
  // 3D angles 90°, 45°, 45°; 2D angles 90°, atan(1/2), atan(2).
  const double e1 = 45.0 - std::atan(0.5) * kDeg, e2 = std::atan(2.0) * kDeg - 45.0;
  EXPECT_NEAR(m.angleErrorMeanDeg, (e1 + e2) / 3.0, 1e-10);
  EXPECT_NEAR(m.angleErrorMaxDeg, std::max(e1, e2), 1e-10);
  EXPECT_NEAR(m.faceAngleErrorDeg[0], (e1 + e2) / 3.0, 1e-10);
  EXPECT_NEAR(m.fDeg, (e1 * e1 + e2 * e2) / 3.0, 1e-9);  // one triangle: every vertex is boundary
}

TEST(ComputeMetrics, AnisotropicTwoTriangleMeshByHand) {
  // uv: v3 moved to (0, 3). Face 0 is the identity, face 1 maps (0,0),(1,1),(0,3) → (0,0),(1,1),(0,1).
  const segment::Mesh mesh = unitSquare();
  const DistortionMetrics m = computeMetrics(mesh, {{0, 0}, {1, 0}, {1, 1}, {0, 3}});
  // Σ|A2| = 0.5 + 1.5 = 2, ΣA3 = 1.
  EXPECT_NEAR(m.scale, std::sqrt(0.5), kTol);
  // Face 0: J = I/scale = √2·I. Face 1: J = √2·[[1, 0], [2/3, 1/3]], Γ² + γ² = 2·14/9.
  EXPECT_NEAR(m.faceL2[0], std::sqrt(2.0), kTol);
  EXPECT_NEAR(m.faceLinf[0], std::sqrt(2.0), kTol);
  EXPECT_NEAR(m.faceL2[1], std::sqrt(14.0) / 3.0, kTol);
  EXPECT_NEAR(m.faceLinf[1], std::sqrt(14.0 + 4.0 * std::sqrt(10.0)) / 3.0, kTol);
  // L2(M)² = (2·0.5 + 14/9·0.5) / 1 = 16/9.
  EXPECT_NEAR(m.l2, 4.0 / 3.0, kTol);
  EXPECT_NEAR(m.linf, std::sqrt(14.0 + 4.0 * std::sqrt(10.0)) / 3.0, kTol);
  // α_T = 1/2, 1/2; β_T = 1/4, 3/4 → E = 1/2 and 1 − (1/2)/(3/4) = 1/3.
  EXPECT_NEAR(m.faceAreaError[0], 0.5, kTol);
  EXPECT_NEAR(m.faceAreaError[1], 1.0 / 3.0, kTol);
  EXPECT_NEAR(m.e, 5.0 / 12.0, kTol);
  EXPECT_NEAR(m.faceAreaRatio[0], 0.5, kTol);
  EXPECT_NEAR(m.faceAreaRatio[1], 1.5, kTol);
  EXPECT_NEAR(m.areaRatioP1, 0.5, kTol);
  EXPECT_NEAR(m.areaRatioP50, 0.5, kTol);  // nearest rank: ⌈0.5·2⌉ = 1st
  EXPECT_NEAR(m.areaRatioP99, 1.5, kTol);
  EXPECT_EQ(m.flips, 0u);
}

TEST(ComputeMetrics, KnownAngleChangeGivesBothFormsOfF) {
  // 3D right isosceles (90°, 45°, 45°) mapped to an equilateral triangle (60° each). Single
  // triangle: all vertices are boundary, φ = β.
  const segment::Mesh mesh = rightTriangle();
  const DistortionMetrics m = computeMetrics(mesh, {{0, 0}, {1, 0}, {0.5, std::sqrt(3.0) / 2.0}});
  EXPECT_NEAR(m.fDeg, (30.0 * 30.0 + 15.0 * 15.0 + 15.0 * 15.0) / 3.0, 1e-9);
  // ((π/3 − π/2)/(π/2))² + 2·((π/3 − π/4)/(π/4))² = 1/9 + 2/9, divided by 3.
  EXPECT_NEAR(m.fAbf, 1.0 / 9.0, kTol);
  EXPECT_NEAR(m.angleErrorMeanDeg, 20.0, 1e-10);
  EXPECT_NEAR(m.angleErrorMaxDeg, 30.0, 1e-10);
}

TEST(ComputeMetrics, InteriorVertexAnglesAreRescaledToTwoPi) {
  // A cone: apex (interior vertex 0) above a hexagonal ring (boundary), mapped to a regular hexagon.
  const double h = 0.5;
  segment::Mesh mesh;
  std::vector<Vec2d> uv;
  mesh.positions.push_back({0, 0, h});
  uv.push_back({0, 0});
  for (int k = 0; k < 6; ++k) {
    const double t = k * kPi / 3.0;
    mesh.positions.push_back({std::cos(t), std::sin(t), 0});
    uv.push_back({std::cos(t), std::sin(t)});
  }
  for (std::uint32_t k = 0; k < 6; ++k) mesh.faces.push_back({0, k + 1, (k + 1) % 6 + 1});
  const DistortionMetrics m = computeMetrics(mesh, uv);

  const double apex = std::acos((0.5 + h * h) / (1.0 + h * h));  // 3D angle at the apex
  ASSERT_LT(6.0 * apex, 2.0 * kPi);
  const double ring = (kPi - apex) / 2.0;  // isosceles: ring vertices keep β
  const double alpha = kPi / 3.0;          // every 2D angle
  // Apex: φ = apex·2π/(6·apex) = π/3 = α, so the apex corners add nothing.
  const double ringDeg = (alpha - ring) * kDeg;
  EXPECT_NEAR(m.fDeg, 12.0 * ringDeg * ringDeg / 18.0, 1e-9);
  const double ringRel = (alpha - ring) / ring;
  EXPECT_NEAR(m.fAbf, 12.0 * ringRel * ringRel / 18.0, kTol);
  // The angle error uses the unscaled β: the apex corners count there.
  const double apexDeg = (alpha - apex) * kDeg;
  EXPECT_NEAR(m.angleErrorMeanDeg, (6.0 * std::abs(apexDeg) + 12.0 * std::abs(ringDeg)) / 18.0, 1e-10);
}

TEST(ComputeMetrics, FlippedFaceCountsAsFlip) {
  // v3 moved across the diagonal: face (0, 2, 3) becomes clockwise.
  const segment::Mesh mesh = unitSquare();
  const DistortionMetrics m = computeMetrics(mesh, {{0, 0}, {1, 0}, {1, 1}, {1.5, 0.5}});
  EXPECT_EQ(m.flips, 1u);
  EXPECT_EQ(m.degenerate, 0u);
  EXPECT_TRUE(std::isfinite(m.l2));
  expectNoNan(m);
}

TEST(ComputeMetrics, MirroredTriangleIsAFlipWithIdealStretch) {
  // Metrics use |A2| and geometric angles: a mirror image is isometric apart from the flip.
  const segment::Mesh mesh = rightTriangle();
  const DistortionMetrics m = computeMetrics(mesh, {{0, 0}, {-1, 0}, {0, 1}});
  EXPECT_EQ(m.flips, 1u);
  EXPECT_NEAR(m.l2, 1.0, kTol);
  EXPECT_NEAR(m.linf, 1.0, kTol);
  EXPECT_NEAR(m.fDeg, 0.0, kTol);
  EXPECT_NEAR(m.e, 0.0, kTol);
}

TEST(ComputeMetrics, DegenerateFaceGivesInfiniteStretchAndNoNan) {
  // v3 on the diagonal: face (0, 2, 3) has zero 2D area.
  const segment::Mesh mesh = unitSquare();
  const DistortionMetrics m = computeMetrics(mesh, {{0, 0}, {1, 0}, {1, 1}, {0.5, 0.5}});
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(m.degenerate, 1u);
  EXPECT_EQ(m.flips, 0u);
  EXPECT_EQ(m.l2, inf);
  EXPECT_EQ(m.linf, inf);
  EXPECT_EQ(m.faceL2[1], inf);
  EXPECT_EQ(m.faceLinf[1], inf);
  EXPECT_TRUE(std::isfinite(m.faceL2[0]));
  EXPECT_NEAR(m.faceAreaError[1], 1.0, kTol);
  EXPECT_NEAR(m.faceAreaRatio[1], 0.0, kTol);
  EXPECT_TRUE(std::isfinite(m.fDeg));
  EXPECT_TRUE(std::isfinite(m.e));
  expectNoNan(m);
}

TEST(ComputeMetrics, CollapsedThreeDTriangleGivesNoNan) {
  // A 3D triangle collapsed to a point next to a normal one.
  segment::Mesh mesh = unitSquare();
  mesh.positions.push_back({2, 2, 0});
  mesh.faces.push_back({4, 4, 4});
  const DistortionMetrics m = computeMetrics(mesh, {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {5, 5}});
  EXPECT_EQ(m.degenerate, 1u);  // the uv triangle is a point too
  expectNoNan(m);
}

TEST(ComputeMetrics, AreaRatioPercentilesUseNearestRank) {
  // 100 separate right triangles; face i has its uv scaled by √k (k a permutation of 1..100), so
  // A2 = k/2 and after normalization the ratio is k·50/2525.
  segment::Mesh mesh;
  std::vector<Vec2d> uv;
  std::vector<int> ks;
  for (int i = 0; i < 100; ++i) {
    const int k = (37 * i) % 100 + 1;
    ks.push_back(k);
    const std::uint32_t base = std::uint32_t(mesh.positions.size());
    const double x = 3.0 * i;
    mesh.positions.insert(mesh.positions.end(), {{x, 0, 0}, {x + 1, 0, 0}, {x, 1, 0}});
    const double r = std::sqrt(double(k));
    uv.insert(uv.end(), {{x * 20, 0}, {x * 20 + r, 0}, {x * 20, r}});
    mesh.faces.push_back({base, base + 1, base + 2});
  }
  const DistortionMetrics m = computeMetrics(mesh, uv);
  const double unit = 50.0 / 2525.0;
  EXPECT_NEAR(m.scale, std::sqrt(unit), kTol);
  EXPECT_NEAR(m.areaRatioP1, 1 * unit, kTol);
  EXPECT_NEAR(m.areaRatioP50, 50 * unit, kTol);
  EXPECT_NEAR(m.areaRatioP99, 99 * unit, kTol);
  for (int i = 0; i < 100; ++i) EXPECT_NEAR(m.faceAreaRatio[i], ks[i] * unit, kTol);
}

segment::Mesh bumpyGrid(std::vector<Vec2d>& uv) {
  segment::Mesh mesh = test::makeGrid(100, 100, 0.5);  // 20000 faces: several summation blocks
  uv.clear();
  for (Vec3d& p : mesh.positions) {
    uv.push_back({p.x + 0.1 * std::sin(1.7 * p.y + 0.3 * p.x), p.y + 0.1 * std::cos(1.3 * p.x)});
    p.z = 2.0 * std::sin(0.3 * p.x) * std::cos(0.2 * p.y);
  }
  return mesh;
}

TEST(ComputeMetrics, ResultsAreBitIdenticalForAnyThreadCount) {
  std::vector<Vec2d> uv;
  const segment::Mesh mesh = bumpyGrid(uv);
  DistortionMetrics one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = computeMetrics(mesh, uv);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = computeMetrics(mesh, uv);
  }
  EXPECT_GT(one.fDeg, 0.0);
  EXPECT_GT(one.l2, 1.0);
  EXPECT_EQ(one.scale, two.scale);
  EXPECT_EQ(one.l2, two.l2);
  EXPECT_EQ(one.linf, two.linf);
  EXPECT_EQ(one.fDeg, two.fDeg);
  EXPECT_EQ(one.fAbf, two.fAbf);
  EXPECT_EQ(one.e, two.e);
  EXPECT_EQ(one.angleErrorMeanDeg, two.angleErrorMeanDeg);
  EXPECT_EQ(one.angleErrorMaxDeg, two.angleErrorMaxDeg);
  EXPECT_EQ(one.areaRatioP1, two.areaRatioP1);
  EXPECT_EQ(one.areaRatioP50, two.areaRatioP50);
  EXPECT_EQ(one.areaRatioP99, two.areaRatioP99);
  EXPECT_EQ(one.flips, two.flips);
  EXPECT_EQ(one.faceL2, two.faceL2);
  EXPECT_EQ(one.faceLinf, two.faceLinf);
  EXPECT_EQ(one.faceAreaError, two.faceAreaError);
  EXPECT_EQ(one.faceAngleErrorDeg, two.faceAngleErrorDeg);
  EXPECT_EQ(one.faceAreaRatio, two.faceAreaRatio);
}

TEST(ComputeMetrics, PerFaceOffKeepsTheTotals) {
  std::vector<Vec2d> uv;
  const segment::Mesh mesh = bumpyGrid(uv);
  const DistortionMetrics with = computeMetrics(mesh, uv);
  const DistortionMetrics without = computeMetrics(mesh, uv, MetricsOptions{.perFace = false});
  EXPECT_TRUE(without.faceL2.empty());
  EXPECT_TRUE(without.faceAreaRatio.empty());
  EXPECT_EQ(with.l2, without.l2);
  EXPECT_EQ(with.fDeg, without.fDeg);
  EXPECT_EQ(with.areaRatioP99, without.areaRatioP99);
}

template <typename Fn>
void expectInvalidInput(Fn&& fn, const std::string& fragment) {
  try {
    fn();
    ADD_FAILURE() << "expected InvalidInputError containing \"" << fragment << "\"";
  } catch (const InvalidInputError& e) {
    EXPECT_EQ(e.status(), Status::InvalidInput);
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(ComputeMetrics, RejectsUvOfTheWrongSize) {
  const segment::Mesh mesh = unitSquare();
  expectInvalidInput([&] { computeMetrics(mesh, {{0, 0}, {1, 0}, {1, 1}}); }, "uv has 3 points, but the mesh has 4");
}

TEST(ComputeMetrics, RejectsNanUv) {
  const segment::Mesh mesh = unitSquare();
  expectInvalidInput(
      [&] {
        computeMetrics(mesh, {{0, 0}, {1, 0}, {std::nan(""), 1}, {0, 1}});
      },
      "uv of vertex 2 is not finite");
}

TEST(ComputeMetrics, RejectsZeroTotalArea) {
  const segment::Mesh mesh = unitSquare();
  expectInvalidInput([&] { computeMetrics(mesh, {{1, 1}, {1, 1}, {1, 1}, {1, 1}}); }, "total 2D area");
  segment::Mesh flat = unitSquare();
  for (Vec3d& p : flat.positions) p.y = 0.0;
  expectInvalidInput([&] { computeMetrics(flat, identityUv(unitSquare())); }, "total 3D area");
  expectInvalidInput([&] { computeMetrics(segment::Mesh{}, {}); }, "total 3D area");
}

TEST(ComputeMetrics, RejectsFaceIndexOutOfRange) {
  segment::Mesh mesh = unitSquare();
  mesh.faces.push_back({0, 1, 9});
  expectInvalidInput([&] { computeMetrics(mesh, identityUv(unitSquare())); }, "face 2 references vertex 9");
}

}  // namespace
}  // namespace unfurl::flatten
