// Joint 2D alignment: known offsets and rotations recovered exactly, robustness to outliers, a chain
// of three segments, unplaceable segments reported, the residual warp closing a smooth bend.

#include "unfurl/merge/alignment.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "test_support.hpp"

namespace unfurl::merge {
namespace {

// Matches of a pair whose B frame is A's moved by `truth` (b = truth⁻¹... : a = truth(b)), over a
// grid of points of the overlap [x0, x1] × [0, 40] in A's frame.
PairMatches matchesFrom(std::size_t a, std::size_t b, const Similarity2& bToA, double x0, double x1) {
  PairMatches p;
  p.a = a;
  p.b = b;
  const Similarity2 aToB = bToA.inverse();
  for (double y = 0.0; y <= 40.0; y += 2.0) {
    for (double x = x0; x <= x1; x += 2.0) {
      p.uvA.push_back({x, y});
      p.uvB.push_back(aToB.apply({x, y}));
    }
  }
  return p;
}

Similarity2 rigid(double angle, Vec2d t) {
  Similarity2 s;
  s.c = std::cos(angle);
  s.s = std::sin(angle);
  s.t = t;
  return s;
}

void expectSameMap(const CanvasPlacement& placement, const Similarity2& truth, double tolerance) {
  for (const Vec2d p : {Vec2d{0, 0}, Vec2d{100, 0}, Vec2d{0, 100}, Vec2d{-50, 30}}) {
    const Vec2d got = placement.apply(p), want = truth.apply(p);
    EXPECT_NEAR(got.x, want.x, tolerance) << p.x << " " << p.y;
    EXPECT_NEAR(got.y, want.y, tolerance) << p.x << " " << p.y;
  }
}

TEST(Alignment, RecoversAKnownOffsetExactly) {
  const Similarity2 truth = rigid(0.0, {-180.0, 3.5});
  const std::vector<PairMatches> pairs{matchesFrom(0, 1, truth, 150.0, 200.0)};
  for (const AlignmentModel model : {AlignmentModel::Translation, AlignmentModel::Rigid, AlignmentModel::Similarity}) {
    AlignmentOptions options;
    options.model = model;
    const AlignmentResult r = alignSegments(2, pairs, options);
    EXPECT_TRUE(r.converged) << alignmentModelName(model);
    expectSameMap(r.placements[0], Similarity2{}, 0.0);
    expectSameMap(r.placements[1], truth, 1e-6);
    EXPECT_LT(r.rms, 1e-6);
  }
}

TEST(Alignment, RecoversAKnownRotationAndScale) {
  const Similarity2 turn = rigid(0.2, {-150.0, 20.0});
  AlignmentOptions options;
  const AlignmentResult r = alignSegments(2, {matchesFrom(0, 1, turn, 120.0, 200.0)}, options);
  expectSameMap(r.placements[1], turn, 1e-6);
  EXPECT_NEAR(r.placements[1].transform.scale(), 1.0, 1e-12);  // rigid keeps the scale
  Similarity2 grown = turn;
  grown.c *= 1.05;
  grown.s *= 1.05;
  options.model = AlignmentModel::Similarity;
  const AlignmentResult s = alignSegments(2, {matchesFrom(0, 1, grown, 120.0, 200.0)}, options);
  expectSameMap(s.placements[1], grown, 1e-6);
  // A rigid fit of scaled data leaves a residual, a translation fit a larger one.
  options.model = AlignmentModel::Rigid;
  const double rigidRms = alignSegments(2, {matchesFrom(0, 1, grown, 120.0, 200.0)}, options).rms;
  options.model = AlignmentModel::Translation;
  const double shiftRms = alignSegments(2, {matchesFrom(0, 1, grown, 120.0, 200.0)}, options).rms;
  EXPECT_GT(rigidRms, 0.1);
  EXPECT_GT(shiftRms, rigidRms);
}

TEST(Alignment, HuberLossIgnoresAFewGrossOutliers) {
  const Similarity2 truth = rigid(-0.1, {-160.0, 8.0});
  PairMatches p = matchesFrom(0, 1, truth, 150.0, 200.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> far(-80.0, 80.0);
  for (std::size_t i = 0; i < p.uvB.size(); i += 20) p.uvB[i] += Vec2d{far(rng), far(rng)};  // 5 % outliers
  AlignmentOptions options;
  options.huberDelta = 0.5;
  const AlignmentResult robust = alignSegments(2, {p}, options);
  expectSameMap(robust.placements[1], truth, 0.05);
  options.huberDelta = 1e6;  // plain least squares
  const AlignmentResult plain = alignSegments(2, {p}, options);
  const Vec2d err = plain.placements[1].apply({175, 20}) - truth.apply({175, 20});
  EXPECT_GT(std::sqrt(dot(err, err)), 0.2);
}

TEST(Alignment, SolvesAChainJointlyAndReportsUnplacedSegments) {
  // 0 — 1 — 2 in a row, 3 overlapping nothing.
  const Similarity2 t1 = rigid(0.05, {-170.0, 2.0}), t12 = rigid(-0.03, {-160.0, -1.0});
  Similarity2 t2;  // 2's frame into 0's: t1 ∘ t12
  {
    const Vec2d o = t1.apply(t12.apply({0, 0})), ex = t1.apply(t12.apply({1, 0})) - o;
    t2.c = ex.x;
    t2.s = ex.y;
    t2.t = o;
  }
  const std::vector<PairMatches> pairs{matchesFrom(0, 1, t1, 150.0, 200.0), matchesFrom(1, 2, t12, 140.0, 190.0)};
  const AlignmentResult r = alignSegments(4, pairs, {});
  expectSameMap(r.placements[1], t1, 1e-6);
  expectSameMap(r.placements[2], t2, 1e-6);
  EXPECT_TRUE(r.placements[2].placed);
  EXPECT_FALSE(r.placements[3].placed);
  EXPECT_EQ(r.unplaced, 1u);
  expectSameMap(r.placements[3], Similarity2{}, 0.0);
}

TEST(Alignment, ResidualWarpClosesASmoothBend) {
  // B's frame is bent: a = b + (0, 0.002 (b.x − 100)²) — no similarity fits it.
  PairMatches p;
  p.a = 0;
  p.b = 1;
  for (double y = 0.0; y <= 40.0; y += 2.0) {
    for (double x = 150.0; x <= 200.0; x += 1.0) {
      p.uvA.push_back({x, y});
      p.uvB.push_back(Vec2d{x - 140.0, y - 0.002 * (x - 175.0) * (x - 175.0)});
    }
  }
  AlignmentOptions options;
  const AlignmentResult rigidOnly = alignSegments(2, {p}, options);
  options.warp = true;
  options.warpRegularization = 1e-3;
  const AlignmentResult warped = alignSegments(2, {p}, options);
  EXPECT_GT(rigidOnly.rms, 0.2);
  EXPECT_NEAR(warped.rmsWithoutWarp, rigidOnly.rms, 1e-9);
  EXPECT_LT(warped.rms, 0.02);
  EXPECT_FALSE(warped.placements[1].warp.empty());
  EXPECT_TRUE(warped.placements[0].warp.empty());  // the fixed segment is never warped
}

TEST(Alignment, ThinPlateSplineInterpolatesWithoutRegularization) {
  const std::vector<Vec2d> centres{{0, 0}, {10, 0}, {0, 10}, {10, 10}, {5, 4}};
  const std::vector<Vec2d> values{{1, 0}, {0, 2}, {-1, 1}, {3, 3}, {0.5, -2}};
  const ThinPlateSpline tps = fitThinPlateSpline(centres, values, 0.0);
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const Vec2d d = tps.displacement(centres[i]);
    EXPECT_NEAR(d.x, values[i].x, 1e-9);
    EXPECT_NEAR(d.y, values[i].y, 1e-9);
  }
  // An affine field is reproduced exactly everywhere (the spline's bending part vanishes).
  std::vector<Vec2d> affine;
  for (const Vec2d c : centres) affine.push_back({0.5 + 0.1 * c.x - 0.2 * c.y, -1.0 + 0.3 * c.y});
  const ThinPlateSpline a = fitThinPlateSpline(centres, affine, 2.0);
  const Vec2d at = a.displacement({3, 7});
  EXPECT_NEAR(at.x, 0.5 + 0.3 - 1.4, 1e-9);
  EXPECT_NEAR(at.y, -1.0 + 2.1, 1e-9);
}

TEST(Alignment, RejectsBadPairsAndDegenerateOverlaps) {
  PairMatches p = matchesFrom(0, 1, rigid(0.0, {1, 1}), 0.0, 10.0);
  test::expectError([&] { alignSegments(1, {p}, {}); }, Status::InvalidInput, {"pair 0", "segments 0 and 1"});
  PairMatches bad = p;
  bad.uvB[3].x = std::nan("");
  test::expectError([&] { alignSegments(2, {bad}, {}); }, Status::InvalidInput, {"pair 0", "match 3"});
  PairMatches one;
  one.a = 0;
  one.b = 1;
  one.uvA = {{1, 1}};
  one.uvB = {{2, 2}};
  test::expectError([&] { alignSegments(2, {one}, {}); }, Status::Solver, {"do not determine"});
  AlignmentOptions translation;
  translation.model = AlignmentModel::Translation;  // one match determines a translation
  EXPECT_NEAR(alignSegments(2, {one}, translation).placements[1].transform.t.x, -1.0, 1e-12);
  test::expectError([] { parseAlignmentModel("affine"); }, Status::InvalidInput, {"affine", "rigid"});
}

}  // namespace
}  // namespace unfurl::merge
