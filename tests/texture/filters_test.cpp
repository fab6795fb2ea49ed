// Neighbourhood filters: known answers on small sample sets.

#include "unfurl/texture/filters.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "test_support.hpp"

namespace unfurl::texture {
namespace {

float run(Filter f, const std::vector<float>& v, const IntegralOptions& o = {}) {
  std::vector<float> scratch(v.size());
  return applyFilter(f, v.data(), v.size(), scratch.data(), o);
}

TEST(Filters, OrderStatisticsAndMeans) {
  const std::vector<float> v{5, 1, 9, 3, 7};
  EXPECT_EQ(run(Filter::Max, v), 9.0f);
  EXPECT_EQ(run(Filter::Min, v), 1.0f);
  EXPECT_FLOAT_EQ(run(Filter::Mean, v), 5.0f);
  EXPECT_EQ(run(Filter::Median, v), 5.0f);
  EXPECT_FLOAT_EQ(run(Filter::Median, {4, 1, 3, 2}), 2.5f);
  EXPECT_EQ(run(Filter::Max, {-3}), -3.0f);
}

TEST(Filters, TrimmedMeanDropsFifteenPercentAtEachEnd) {
  // 20 samples: 3 dropped at each end; outliers there do not count.
  std::vector<float> v;
  for (int i = 1; i <= 20; ++i) v.push_back(float(i));
  v[0] = -1000.0f;
  v[19] = 1000.0f;
  EXPECT_FLOAT_EQ(run(Filter::TrimmedMean, v), 10.5f);  // mean of 4..17
  // 65 samples (the Vesuvius layer count): 9 dropped at each end.
  std::vector<float> w(65);
  for (int i = 0; i < 65; ++i) w[i] = float(i);
  EXPECT_FLOAT_EQ(run(Filter::TrimmedMean, w), 32.0f);
  EXPECT_EQ(run(Filter::TrimmedMean, {7}), 7.0f);
  EXPECT_FLOAT_EQ(run(Filter::TrimmedMean, {1, 100}), 50.5f);  // nothing dropped below 7 samples
}

TEST(Filters, FiltersDoNotModifyTheSamples) {
  const std::vector<float> v{3, 1, 2};
  std::vector<float> copy = v, scratch(3);
  applyFilter(Filter::Median, copy.data(), copy.size(), scratch.data());
  EXPECT_EQ(copy, v);
}

TEST(Filters, IntegralWeightings) {
  const std::vector<float> v{1, 2, 3, 4, 5};  // t = −1, −0.5, 0, 0.5, 1
  EXPECT_FLOAT_EQ(run(Filter::Integral, v), 15.0f);
  IntegralOptions linear;
  linear.weight = IntegralWeight::Linear;
  // w = 0, 0.25, 0.5, 0.75, 1 → 0 + 0.5 + 1.5 + 3 + 5
  EXPECT_FLOAT_EQ(run(Filter::Integral, v, linear), 10.0f);
  linear.direction = -1;  // w = 1, 0.75, 0.5, 0.25, 0 → 1 + 1.5 + 1.5 + 1
  EXPECT_FLOAT_EQ(run(Filter::Integral, v, linear), 5.0f);
  linear.normalize = true;  // Σw = 2.5
  EXPECT_FLOAT_EQ(run(Filter::Integral, v, linear), 2.0f);
  IntegralOptions expo;
  expo.weight = IntegralWeight::ExpDifference;
  expo.base = 3.0;
  expo.scale = 1.0;
  expo.exponent = std::log(2.0);  // weight doubles per unit above 3
  double expected = 0.0;
  for (float x : v) expected += std::pow(2.0, x - 3.0) * x;
  EXPECT_NEAR(run(Filter::Integral, v, expo), expected, 1e-5);
  expo.scale = 0.0;
  test::expectError([&] { run(Filter::Integral, v, expo); }, Status::InvalidInput, {"positive scale"});
}

TEST(Filters, NamesRoundTripAndVcNamesAreAccepted) {
  for (Filter f : {Filter::Max, Filter::Min, Filter::Mean, Filter::Median, Filter::TrimmedMean, Filter::Integral}) {
    EXPECT_EQ(parseFilter(filterName(f)), f);
  }
  EXPECT_EQ(parseFilter("median-average"), Filter::TrimmedMean);
  test::expectError([] { parseFilter("mode"); }, Status::InvalidInput, {"mode", "trimmed-mean"});
  std::vector<float> none;
  test::expectError([&] { applyFilter(Filter::Max, none.data(), 0, none.data()); }, Status::InvalidInput,
                    {"at least one"});
}

}  // namespace
}  // namespace unfurl::texture
