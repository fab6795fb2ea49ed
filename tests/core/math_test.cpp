// Small math helpers: known answers.

#include "unfurl/core/math.hpp"

#include <gtest/gtest.h>

namespace unfurl {
namespace {

TEST(Correlation, IsOneForAffinePairsMinusOneForReversedAndZeroForConstants) {
  Correlation same, reversed, constant, empty;
  for (int i = 0; i < 10; ++i) {
    same.add(i, 3.0 * i + 7.0);
    reversed.add(i, -0.5 * i);
    constant.add(i, 4.0);
  }
  EXPECT_NEAR(same.value(), 1.0, 1e-12);
  EXPECT_NEAR(reversed.value(), -1.0, 1e-12);
  EXPECT_EQ(constant.value(), 0.0);
  EXPECT_EQ(empty.value(), 0.0);
  Correlation half;  // four agreeing pairs, two disagreeing: (4 − 2) / 6
  half.add(0, 0);
  half.add(1, 1);
  half.add(0, 1);
  half.add(1, 0);
  half.add(0, 0);
  half.add(1, 1);
  EXPECT_NEAR(half.value(), 1.0 / 3.0, 1e-12);
}

}  // namespace
}  // namespace unfurl
