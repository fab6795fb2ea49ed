#include <gtest/gtest.h>

#include <cmath>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/abf.hpp"
#include "unfurl/flatten/lscm.hpp"

using namespace unfurl;
using namespace unfurl::flatten;

TEST(AbfPlusPlus, MatchesTheFullKktSolutionOfAbf) {
  const auto mesh = test::makeSphericalCap(12, 15.0, 6.0);
  const AbfResult full = solveAnglesAbf(mesh);
  AbfOptions fresh;
  fresh.chordSteps = false;  // every step on its own factorization, as ABF's
  const AbfResult reduced = solveAnglesAbfPlusPlus(mesh, fresh);
  ASSERT_TRUE(full.converged);
  ASSERT_TRUE(reduced.converged);
  EXPECT_EQ(full.iterations, reduced.iterations);  // same iterates up to round-off
  ASSERT_EQ(full.angles.size(), reduced.angles.size());
  for (std::size_t c = 0; c < full.angles.size(); ++c) EXPECT_NEAR(full.angles[c], reduced.angles[c], 1e-9);
  EXPECT_NEAR(full.energy, reduced.energy, 1e-9 * full.energy);
}

// Chord steps (the earlier factorization with the new system) near the solution: the same angles
// as fresh Newton steps, with fewer factorizations; a chord step is kept only when it cuts the
// residual by chordReduction.
TEST(AbfPlusPlus, ChordStepsReachTheSameAnglesWithFewerFactorizations) {
  const auto mesh = test::makeSphericalCap(30, 20.0, 10.0);
  AbfOptions fresh;
  fresh.chordSteps = false;
  const AbfResult reference = solveAnglesAbfPlusPlus(mesh, fresh);
  const AbfResult chord = solveAnglesAbfPlusPlus(mesh);
  ASSERT_TRUE(reference.converged);
  ASSERT_TRUE(chord.converged) << chord.gradientNorm;
  EXPECT_EQ(reference.phases.chordSystems, 0);
  EXPECT_GT(chord.phases.chordSystems, 0);
  EXPECT_LT(chord.phases.systems - chord.phases.chordSystems, reference.phases.systems);  // factorizations
  for (std::size_t c = 0; c < chord.angles.size(); ++c) EXPECT_NEAR(chord.angles[c], reference.angles[c], 1e-9);
  for (std::size_t k = 1; k < chord.gradientHistory.size(); ++k) {
    EXPECT_LT(chord.gradientHistory[k], chord.gradientHistory[k - 1]) << "iteration " << k + 1;
  }
  AbfOptions bad;
  bad.chordReduction = 1.0;
  EXPECT_THROW(solveAnglesAbfPlusPlus(mesh, bad), InvalidInputError);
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

TEST(AbfPlusPlus, EnergyIsBelowThatOfAnyOtherPlanarLayoutsAngles) {
  // The angles of any valid planar layout satisfy every ABF constraint, so the ABF++ minimum can
  // only be lower: compare with the LSCM map's angles and with a second, perturbed layout's.
  const auto mesh = test::makeSphericalCap(14, 15.0, 7.0);
  const AbfResult abf = solveAnglesAbfPlusPlus(mesh);
  ASSERT_TRUE(abf.converged);
  const auto uv = lscm(mesh).uv;
  for (double jitter : {0.0, 0.05}) {
    std::vector<Vec2d> layout = uv;
    for (std::size_t v = 0; v < layout.size(); ++v) layout[v].x += jitter * std::sin(double(v));
    double energy = 0.0;
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const Vec2d p = layout[mesh.faces[f][k]];
        const Vec2d a = layout[mesh.faces[f][(k + 1) % 3]] - p, b = layout[mesh.faces[f][(k + 2) % 3]] - p;
        const double angle = std::atan2(std::abs(cross(a, b)), dot(a, b));
        const double phi = abf.optimalAngles[3 * f + k];
        energy += (angle - phi) * (angle - phi) / (phi * phi);
      }
    }
    EXPECT_LT(abf.energy, energy) << "jitter " << jitter;
  }
  // And the Newton iterations drive the residual down to the tolerance.
  ASSERT_FALSE(abf.gradientHistory.empty());
  EXPECT_LT(abf.gradientHistory.back(), AbfOptions{}.gradientTolerance);
}
