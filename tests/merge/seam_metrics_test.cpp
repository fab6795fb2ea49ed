// Seam displacement statistics: known answers for constant, mixed and weighted displacements.

#include "unfurl/merge/seam_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "test_support.hpp"

namespace unfurl::merge {
namespace {

TEST(SeamMetrics, AConstantShiftIsItsOwnMeanRmsAndBaselineShift) {
  const std::vector<Vec2d> d(50, Vec2d{3.0, -4.0});
  const DisplacementStats s = displacementStats(d);
  EXPECT_EQ(s.count, 50u);
  EXPECT_DOUBLE_EQ(s.mean.x, 3.0);
  EXPECT_DOUBLE_EQ(s.mean.y, -4.0);
  EXPECT_DOUBLE_EQ(s.rms, 5.0);
  EXPECT_DOUBLE_EQ(s.p95, 5.0);
  EXPECT_DOUBLE_EQ(s.max, 5.0);
  EXPECT_DOUBLE_EQ(s.baselineShift, -4.0);  // text along +u: the baseline moves along v
  // Text running along +v: the perpendicular is −u.
  EXPECT_DOUBLE_EQ(displacementStats(d, {}, {0.0, 2.0}).baselineShift, -3.0);
}

TEST(SeamMetrics, PercentileAndRmsFollowTheWeights) {
  // 90 displacements of length 1, 10 of length 10: unweighted p95 is 10; RMS sqrt((90 + 1000)/100).
  std::vector<Vec2d> d(90, Vec2d{1.0, 0.0});
  d.insert(d.end(), 10, Vec2d{0.0, 10.0});
  const DisplacementStats s = displacementStats(d);
  EXPECT_DOUBLE_EQ(s.p95, 10.0);
  EXPECT_NEAR(s.rms, std::sqrt(10.9), 1e-12);
  EXPECT_NEAR(s.mean.x, 0.9, 1e-12);
  EXPECT_NEAR(s.mean.y, 1.0, 1e-12);
  // The long ones weigh 1/100 each: they fall beyond the 95 % mass.
  std::vector<double> w(90, 1.0);
  w.insert(w.end(), 10, 0.01);
  const DisplacementStats ws = displacementStats(d, w);
  EXPECT_DOUBLE_EQ(ws.p95, 1.0);
  EXPECT_DOUBLE_EQ(ws.max, 10.0);
  EXPECT_NEAR(ws.rms, std::sqrt((90.0 + 10.0) / 90.1), 1e-12);
}

TEST(SeamMetrics, EmptyIsZeroAndBadInputIsRefused) {
  EXPECT_EQ(displacementStats({}).count, 0u);
  test::expectError([] { displacementStats({{1, 1}}, {1.0, 2.0}); }, Status::InvalidInput, {"weights"});
  test::expectError([] { displacementStats({{1, 1}}, {0.0}); }, Status::InvalidInput, {"displacement 0"});
  test::expectError([] { displacementStats({{std::nan(""), 1}}); }, Status::InvalidInput, {"displacement 0"});
}

}  // namespace
}  // namespace unfurl::merge
