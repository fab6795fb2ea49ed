#include <gtest/gtest.h>

#include <cmath>

#include "test_support.hpp"
#include "unfurl/flatten/abf.hpp"

using namespace unfurl;
using namespace unfurl::flatten;

TEST(AbfPlusPlus, MatchesTheFullKktSolutionOfAbf) {
  const auto mesh = test::makeSphericalCap(12, 15.0, 6.0);
  const AbfResult full = solveAnglesAbf(mesh);
  const AbfResult reduced = solveAnglesAbfPlusPlus(mesh);
  ASSERT_TRUE(full.converged);
  ASSERT_TRUE(reduced.converged);
  EXPECT_EQ(full.iterations, reduced.iterations);  // same iterates up to round-off
  ASSERT_EQ(full.angles.size(), reduced.angles.size());
  for (std::size_t c = 0; c < full.angles.size(); ++c) EXPECT_NEAR(full.angles[c], reduced.angles[c], 1e-9);
  EXPECT_NEAR(full.energy, reduced.energy, 1e-9 * full.energy);
}

TEST(AbfPlusPlus, ConvergesWithConstraintsSatisfiedOnACurvedPatch) {
  const auto mesh = test::makeSphericalCap(30, 20.0, 10.0);
  const AbfResult r = solveAnglesAbfPlusPlus(mesh);
  ASSERT_TRUE(r.converged) << r.gradientNorm;
  EXPECT_LT(r.maxTriangleResidual, 1e-9);
  EXPECT_LT(r.maxVertexResidual, 1e-9);
  EXPECT_LT(r.maxWheelResidual, 1e-9);
  EXPECT_LE(r.iterations, 10);
}

TEST(AbfPlusPlus, UniformWeightsAreAnOption) {
  const auto mesh = test::makeSphericalCap(10, 12.0, 5.0);
  AbfOptions options;
  options.optimalAngleWeights = false;
  const AbfResult uniform = solveAnglesAbfPlusPlus(mesh, options);
  const AbfResult weighted = solveAnglesAbfPlusPlus(mesh);
  ASSERT_TRUE(uniform.converged);
  double e = 0.0;
  for (std::size_t c = 0; c < uniform.angles.size(); ++c) {
    e += (uniform.angles[c] - uniform.optimalAngles[c]) * (uniform.angles[c] - uniform.optimalAngles[c]);
  }
  EXPECT_NEAR(uniform.energy, e, 1e-12 + 1e-9 * e);
  EXPECT_NE(uniform.angles, weighted.angles);
}
