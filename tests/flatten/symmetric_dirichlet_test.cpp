#include "symmetric_dirichlet.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace {

using unfurl::flatten::detail::Jacobian2;
using unfurl::flatten::detail::symmetricDirichletExcess;
using unfurl::flatten::detail::symmetricDirichletGradient;
using unfurl::flatten::detail::symmetricDirichletHessianPsd;

Jacobian2 shifted(Jacobian2 j, int k, double h) {
  double* x[4] = {&j.a, &j.b, &j.c, &j.d};
  *x[k] += h;
  return j;
}

double component(const Jacobian2& j, int k) {
  const double x[4] = {j.a, j.b, j.c, j.d};
  return x[k];
}

/// The Hessian by central differences of the analytic gradient.
Eigen::Matrix4d numericHessian(const Jacobian2& j) {
  Eigen::Matrix4d m;
  const double h = 1e-6;
  for (int c = 0; c < 4; ++c) {
    const Jacobian2 plus = symmetricDirichletGradient(shifted(j, c, h));
    const Jacobian2 minus = symmetricDirichletGradient(shifted(j, c, -h));
    for (int r = 0; r < 4; ++r) m(r, c) = (component(plus, r) - component(minus, r)) / (2.0 * h);
  }
  return m;
}

Eigen::Matrix4d analyticPsd(const Jacobian2& j) {
  double h[16];
  symmetricDirichletHessianPsd(j, h);
  return Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(h);
}

TEST(SymmetricDirichlet, GradientMatchesDifferencesOfTheEnergy) {
  const Jacobian2 j{1.3, -0.2, 0.4, 0.8};
  const Jacobian2 g = symmetricDirichletGradient(j);
  for (int k = 0; k < 4; ++k) {
    const double h = 1e-6;
    const double numeric =
        (symmetricDirichletExcess(shifted(j, k, h)) - symmetricDirichletExcess(shifted(j, k, -h))) / (2.0 * h);
    EXPECT_NEAR(component(g, k), numeric, 1e-6 * (1.0 + std::abs(numeric))) << "component " << k;
  }
}

// Where the Hessian is positive semidefinite (an isometry, a pure scaling: only the rotation is a flat
// direction) the projection leaves it unchanged: the analytic matrix equals the differences of the
// gradient.
TEST(SymmetricDirichlet, ProjectedHessianEqualsDifferencesWhereTheHessianIsPositive) {
  for (const Jacobian2 j :
       {Jacobian2{1.0, 0.0, 0.0, 1.0}, Jacobian2{0.8, 0.6, -0.6, 0.8}, Jacobian2{1.2, 0.0, 0.0, 1.2}}) {
    const Eigen::Matrix4d numeric = numericHessian(j);
    ASSERT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(numeric).eigenvalues().minCoeff(), -1e-7);
    EXPECT_LT((analyticPsd(j) - numeric).cwiseAbs().maxCoeff(), 1e-6 * numeric.cwiseAbs().maxCoeff());
  }
}

// Far from an isometry the Hessian has negative eigenvalues: the projection keeps the eigenvectors,
// sets those eigenvalues to 0 and keeps the others.
TEST(SymmetricDirichlet, ProjectedHessianDropsOnlyTheNegativeEigenvalues) {
  const Jacobian2 j{3.0, 0.5, -0.2, 0.4};
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> numeric(numericHessian(j));
  ASSERT_LT(numeric.eigenvalues().minCoeff(), -1e-3) << "the fixture should have negative curvature";
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> projected(analyticPsd(j));
  const Eigen::Vector4d expected = numeric.eigenvalues().cwiseMax(0.0);
  Eigen::Vector4d sorted = expected;
  std::sort(sorted.data(), sorted.data() + 4);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(projected.eigenvalues()[k], sorted[k], 1e-5 * (1.0 + std::abs(sorted[k]))) << k;
  }
}

}  // namespace
