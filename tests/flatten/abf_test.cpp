#include "unfurl/flatten/abf.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

using namespace unfurl;
using namespace unfurl::flatten;

namespace {

// E(α) = Σ φ⁻² (α − φ)², recomputed from the result's arrays.
double energyFromAngles(const AbfResult& r) {
  double e = 0.0;
  for (std::size_t c = 0; c < r.angles.size(); ++c) {
    const double d = r.angles[c] - r.optimalAngles[c];
    e += d * d / (r.optimalAngles[c] * r.optimalAngles[c]);
  }
  return e;
}

}  // namespace

TEST(Abf, DevelopableCylinderIsAlreadyOptimal) {
  const auto mesh = test::makeCylinderPatch(12, 6, 10.0, 2.0, 8.0);
  const AbfResult r = solveAnglesAbf(mesh);
  EXPECT_TRUE(r.converged);
  EXPECT_LE(r.iterations, 1);
  EXPECT_LT(r.energy, 1e-20);
  EXPECT_LT(r.maxWheelResidual, 1e-10);
}

TEST(Abf, SphericalCapConvergesWithEveryConstraintSatisfied) {
  const auto mesh = test::makeSphericalCap(10, 12.0, 5.0);
  const AbfResult r = solveAnglesAbf(mesh);
  ASSERT_TRUE(r.converged) << "gradient " << r.gradientNorm;
  EXPECT_GT(r.energy, 0.0);  // a sphere is not developable
  EXPECT_LT(r.maxTriangleResidual, 1e-9);
  EXPECT_LT(r.maxVertexResidual, 1e-9);
  EXPECT_LT(r.maxWheelResidual, 1e-9);
  EXPECT_NEAR(r.energy, energyFromAngles(r), 1e-12 * r.energy);
  // Quadratic convergence at the end: the last gradients fall fast.
  ASSERT_GE(r.gradientHistory.size(), 2u);
  EXPECT_LT(r.gradientHistory.back(), 1e-3 * r.gradientHistory[r.gradientHistory.size() - 2] + 1e-12);
}

TEST(Abf, IterationCapIsReportedAsNotConverged) {
  const auto mesh = test::makeSphericalCap(10, 12.0, 5.0);
  AbfOptions options;
  options.maxIterations = 1;
  const AbfResult r = solveAnglesAbf(mesh, options);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 1);
  EXPECT_GT(r.gradientNorm, options.gradientTolerance);
}

TEST(Abf, RejectsDegenerateTrianglesAndBadOptions) {
  auto mesh = test::makeGrid(2, 2);
  mesh.positions[4] = mesh.positions[0] * 0.5 + mesh.positions[8] * 0.5 + Vec3d{1e-12, 0, 0};
  mesh.positions[4] = (mesh.positions[0] + mesh.positions[1]) * 0.5;  // on an edge: a zero angle
  EXPECT_THROW(solveAnglesAbf(mesh), InvalidInputError);
  AbfOptions bad;
  bad.gradientTolerance = 0.0;
  EXPECT_THROW(solveAnglesAbf(test::makeGrid(2, 2), bad), InvalidInputError);
}

TEST(Abf, CancelStopsTheIteration) {
  const auto mesh = test::makeSphericalCap(10, 12.0, 5.0);
  AbfOptions options;
  options.progress = Progress([](double f, std::string_view) { return f <= 0.0; });
  EXPECT_THROW(solveAnglesAbf(mesh, options), CancelledError);
}
