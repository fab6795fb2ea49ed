#include "sparse_cholesky.hpp"

#include <cholmod.h>
#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "symmetric_permutation.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/huge_pages.hpp"

namespace {

using unfurl::flatten::detail::FactorizationKind;
using unfurl::flatten::detail::SparseCholesky;
using SpMat = Eigen::SparseMatrix<double>;

/// shift·I + the 5-point Laplacian of an nx × ny grid (full symmetric matrix).
SpMat gridLaplacian(int nx, int ny, double shift) {
  std::vector<Eigen::Triplet<double>> t;
  const auto id = [nx](int i, int j) { return j * nx + i; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      double degree = 0.0;
      const auto link = [&](int i2, int j2) {
        if (i2 < 0 || j2 < 0 || i2 >= nx || j2 >= ny) return;
        t.emplace_back(id(i, j), id(i2, j2), -1.0);
        degree += 1.0;
      };
      link(i - 1, j);
      link(i + 1, j);
      link(i, j - 1);
      link(i, j + 1);
      t.emplace_back(id(i, j), id(i, j), degree + shift);
    }
  }
  SpMat a(nx * ny, nx * ny);
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

SpMat lowerOf(const SpMat& a) {
  SpMat lower = a.triangularView<Eigen::Lower>();
  lower.makeCompressed();
  return lower;
}

Eigen::VectorXd testVector(Eigen::Index n, double phase) {
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) b[i] = std::sin(0.37 * double(i) + phase) + 0.1 * double(i % 7);
  return b;
}

/// Relative max-norm difference.
double relativeDifference(const Eigen::MatrixXd& x, const Eigen::MatrixXd& reference) {
  return (x - reference).cwiseAbs().maxCoeff() / reference.cwiseAbs().maxCoeff();
}

/// Two unknowns per vertex of an nx × ny grid coupled by a 2 × 2 block (the layout of ABF++'s and
/// SLIM's systems), full symmetric.
SpMat blockGrid(int nx, int ny, double shift) {
  const SpMat grid = gridLaplacian(nx, ny, shift);
  Eigen::Matrix2d block;
  block << 2.0, 0.5, 0.5, 1.0;
  std::vector<Eigen::Triplet<double>> t;
  for (int k = 0; k < grid.outerSize(); ++k) {
    for (SpMat::InnerIterator it(grid, k); it; ++it) {
      for (int a = 0; a < 2; ++a) {
        for (int b = 0; b < 2; ++b) t.emplace_back(2 * it.row() + a, 2 * it.col() + b, it.value() * block(a, b));
      }
    }
  }
  SpMat a(2 * grid.rows(), 2 * grid.cols());
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

class SparseCholeskyKinds : public ::testing::TestWithParam<FactorizationKind> {};

TEST_P(SparseCholeskyKinds, SolvesLaplacianPlusIdentityLikeEigenLdlt) {
  const SpMat a = gridLaplacian(30, 25, 1.0);
  const Eigen::VectorXd b = testVector(a.rows(), 0.0);
  Eigen::SimplicialLDLT<SpMat> reference(a);
  ASSERT_EQ(reference.info(), Eigen::Success);
  const Eigen::VectorXd expected = reference.solve(b);

  SparseCholesky solver(GetParam());
  EXPECT_FALSE(solver.analyzed());
  solver.analyze(lowerOf(a));
  EXPECT_TRUE(solver.analyzed());
  solver.factorize(lowerOf(a));
  const Eigen::VectorXd x = solver.solve(b);
  EXPECT_LT(relativeDifference(x, expected), 1e-10);
  EXPECT_LT((a * x - b).norm() / b.norm(), 1e-12);
  EXPECT_GE(solver.factorNonzeros(), std::size_t(lowerOf(a).nonZeros()));
  if (GetParam() == FactorizationKind::Supernodal) {
    EXPECT_TRUE(solver.supernodal());
  }
  if (GetParam() == FactorizationKind::Simplicial) {
    EXPECT_FALSE(solver.supernodal());
  }
}

TEST_P(SparseCholeskyKinds, RefactorizationWithNewValuesReusesTheAnalysis) {
  SparseCholesky solver(GetParam());
  const SpMat a1 = gridLaplacian(20, 20, 1.0);
  solver.factorize(lowerOf(a1));  // analyzes on first use
  EXPECT_EQ(solver.analyzeCount(), 1u);
  const double analyzeSeconds = solver.analyzeSeconds();

  const SpMat a2 = gridLaplacian(20, 20, 3.5);  // same pattern, other values
  solver.factorize(lowerOf(a2));
  EXPECT_EQ(solver.analyzeCount(), 1u);
  EXPECT_EQ(solver.analyzeSeconds(), analyzeSeconds);
  const Eigen::VectorXd b = testVector(a2.rows(), 1.0);
  Eigen::SimplicialLDLT<SpMat> reference(a2);
  EXPECT_LT(relativeDifference(solver.solve(b), reference.solve(b)), 1e-10);

  // A different pattern is analyzed again rather than factorized with a stale analysis.
  const SpMat a3 = gridLaplacian(21, 20, 1.0);
  solver.factorize(lowerOf(a3));
  EXPECT_EQ(solver.analyzeCount(), 2u);
  const Eigen::VectorXd b3 = testVector(a3.rows(), 2.0);
  Eigen::SimplicialLDLT<SpMat> reference3(a3);
  EXPECT_LT(relativeDifference(solver.solve(b3), reference3.solve(b3)), 1e-10);
}

// Ordered on the vertex graph of a block matrix, the factorization solves the same system with a
// similar fill.
TEST_P(SparseCholeskyKinds, BlockOrderingSolvesTheSameSystemWithSimilarFill) {
  const SpMat a = blockGrid(40, 30, 1.0);
  const Eigen::VectorXd b = testVector(a.rows(), 0.5);
  Eigen::SimplicialLDLT<SpMat> reference(a);
  ASSERT_EQ(reference.info(), Eigen::Success);

  SparseCholesky plain(GetParam()), blocked(GetParam());
  plain.analyze(lowerOf(a));
  plain.factorize(lowerOf(a));
  blocked.analyze(lowerOf(a), 2);
  blocked.factorize(lowerOf(a));
  EXPECT_EQ(blocked.analyzeCount(), 1u);  // the factorization kept the block analysis
  EXPECT_LT(relativeDifference(blocked.solve(b), reference.solve(b)), 1e-10);
  EXPECT_LT(double(blocked.factorNonzeros()), 1.3 * double(plain.factorNonzeros()));

  // A size that is not a multiple of the block size is analyzed unblocked.
  const SpMat odd = gridLaplacian(7, 5, 1.0);
  SparseCholesky fallback(GetParam());
  fallback.analyze(lowerOf(odd), 2);
  fallback.factorize(lowerOf(odd));
  const Eigen::VectorXd bo = testVector(odd.rows(), 0.0);
  Eigen::SimplicialLDLT<SpMat> referenceOdd(odd);
  EXPECT_LT(relativeDifference(fallback.solve(bo), referenceOdd.solve(bo)), 1e-10);
}

// reorder(): the matrix in the factor's order is P A Pᵀ, factors to the same factor and solves the
// same system, in the original order of the unknowns; values assembled into it later refactor it.
TEST_P(SparseCholeskyKinds, ReorderedMatrixHasTheSameFactorAndSolvesInTheOriginalOrder) {
  const SpMat a = blockGrid(40, 30, 1.0);
  const SpMat lower = lowerOf(a);
  SparseCholesky plain(GetParam()), reordered(GetParam());
  plain.analyze(lower, 2);
  plain.factorize(lower);
  reordered.analyze(lower, 2);
  EXPECT_TRUE(reordered.reorderedIndex().empty());
  std::vector<int> newSlot;
  SpMat b = reordered.reorder(lower, &newSlot);
  const std::vector<int>& position = reordered.reorderedIndex();
  ASSERT_EQ(newSlot.size(), std::size_t(lower.nonZeros()));  // where each value went: a permutation
  std::vector<bool> filled(newSlot.size(), false);
  for (std::size_t k = 0; k < newSlot.size(); ++k) {
    ASSERT_TRUE(newSlot[k] >= 0 && newSlot[k] < int(newSlot.size()) && !filled[std::size_t(newSlot[k])]);
    filled[std::size_t(newSlot[k])] = true;
    EXPECT_EQ(b.valuePtr()[newSlot[k]], lower.valuePtr()[k]);
  }
  ASSERT_EQ(position.size(), std::size_t(a.rows()));
  std::vector<bool> taken(position.size(), false);
  for (int p : position) {
    ASSERT_TRUE(p >= 0 && p < int(position.size()) && !taken[std::size_t(p)]);
    taken[std::size_t(p)] = true;
  }
  ASSERT_EQ(b.nonZeros(), lower.nonZeros());
  for (int j = 0; j < b.outerSize(); ++j) {  // lower triangle, rows sorted in each column
    for (int q = b.outerIndexPtr()[j]; q < b.outerIndexPtr()[j + 1]; ++q) {
      EXPECT_GE(b.innerIndexPtr()[q], j);
      if (q > b.outerIndexPtr()[j]) {
        EXPECT_GT(b.innerIndexPtr()[q], b.innerIndexPtr()[q - 1]);
      }
    }
  }
  for (int j = 0; j < lower.outerSize(); ++j) {
    for (SpMat::InnerIterator it(lower, j); it; ++it) {
      const int r = position[std::size_t(it.row())], c = position[std::size_t(j)];
      EXPECT_EQ(b.coeff(std::max(r, c), std::min(r, c)), it.value());
    }
  }
  reordered.factorize(b);
  EXPECT_EQ(reordered.analyzeCount(), 1u);
  EXPECT_EQ(reordered.factorNonzeros(), plain.factorNonzeros());
  EXPECT_EQ(reordered.supernodal(), plain.supernodal());
  const Eigen::MatrixXd rhs = Eigen::MatrixXd::NullaryExpr(a.rows(), 2, [](Eigen::Index i, Eigen::Index j) {
    return std::sin(0.37 * double(i) + double(j)) + 0.1 * double(i % 7);
  });
  EXPECT_LT(relativeDifference(reordered.solve(rhs), plain.solve(rhs)), 1e-12);
  EXPECT_LT((a * reordered.solve(Eigen::VectorXd(rhs.col(0))) - rhs.col(0)).norm() / rhs.col(0).norm(), 1e-12);

  // New values in the reordered pattern (a larger shift on the diagonal): refactored, not reanalyzed.
  const SpMat a2 = blockGrid(40, 30, 4.0);
  for (int j = 0; j < a2.outerSize(); ++j) {
    for (SpMat::InnerIterator it(a2, j); it; ++it) {
      const int r = position[std::size_t(it.row())], c = position[std::size_t(j)];
      if (r >= c) b.coeffRef(r, c) = it.value();
    }
  }
  reordered.factorize(b);
  EXPECT_EQ(reordered.analyzeCount(), 1u);
  Eigen::SimplicialLDLT<SpMat> reference(a2);
  EXPECT_LT(relativeDifference(reordered.solve(rhs), reference.solve(rhs)), 1e-10);

  // Only the analyzed matrix can be reordered, once; the original pattern is analyzed again.
  EXPECT_THROW(reordered.reorder(lowerOf(blockGrid(10, 10, 1.0))), unfurl::SolverError);
  EXPECT_THROW(reordered.reorder(b), unfurl::SolverError);
  reordered.factorize(lower);
  EXPECT_EQ(reordered.analyzeCount(), 2u);
  EXPECT_TRUE(reordered.reorderedIndex().empty());
  EXPECT_LT(relativeDifference(reordered.solve(rhs), plain.solve(rhs)), 1e-10);
}

// A known answer: unknowns 0, 1, 2 go to 2, 0, 1; B[p(i)][p(j)] = A[i][j], lower, rows sorted.
TEST(SymmetricPermutation, PermutesALowerTriangleAndSaysWhereEachValueWent) {
  SpMat a(3, 3);
  a.insert(0, 0) = 4.0;
  a.insert(1, 0) = 1.0;
  a.insert(1, 1) = 5.0;
  a.insert(2, 1) = 2.0;
  a.insert(2, 2) = 6.0;
  a.makeCompressed();
  std::vector<int> newSlot;
  const SpMat b = unfurl::flatten::detail::permuteSymmetricLower(a, {2, 0, 1}, &newSlot);
  const std::vector<int> outer(b.outerIndexPtr(), b.outerIndexPtr() + 4),
      inner(b.innerIndexPtr(), b.innerIndexPtr() + 5);
  const std::vector<double> values(b.valuePtr(), b.valuePtr() + 5);
  EXPECT_EQ(outer, (std::vector<int>{0, 3, 4, 5}));
  EXPECT_EQ(inner, (std::vector<int>{0, 1, 2, 1, 2}));
  EXPECT_EQ(values, (std::vector<double>{5.0, 2.0, 1.0, 6.0, 4.0}));
  EXPECT_EQ(newSlot, (std::vector<int>{4, 2, 0, 1, 3}));
  EXPECT_THROW(unfurl::flatten::detail::permuteSymmetricLower(a, {0, 1}), unfurl::SolverError);
}

TEST_P(SparseCholeskyKinds, NonPositiveDefiniteMatrixThrowsSolverErrorNamingTheColumn) {
  // The Laplacian shifted by -1.5 is indefinite (its smallest eigenvalue is close to -1.5).
  const SpMat indefinite = gridLaplacian(12, 10, -1.5);
  SparseCholesky solver(GetParam());
  try {
    solver.factorize(lowerOf(indefinite));
    FAIL() << "expected SolverError";
  } catch (const unfurl::SolverError& e) {
    EXPECT_EQ(e.status(), unfurl::Status::Solver);
    EXPECT_NE(std::string(e.what()).find("not positive definite at column "), std::string::npos) << e.what();
  }
  EXPECT_THROW(solver.solve(testVector(indefinite.rows(), 0.0)), unfurl::SolverError);

  // The same object recovers with SPD values on the same pattern.
  const SpMat spd = gridLaplacian(12, 10, 0.5);
  solver.factorize(lowerOf(spd));
  const Eigen::VectorXd b = testVector(spd.rows(), 0.5);
  Eigen::SimplicialLDLT<SpMat> reference(spd);
  EXPECT_LT(relativeDifference(solver.solve(b), reference.solve(b)), 1e-10);
}

TEST(SparseCholesky, ZeroPivotColumnIsTheOneNamed) {
  // Diagonal matrix, SPD except column 3, which is negative: whatever the ordering, the failing
  // pivot maps back to column 3 of A.
  SpMat a(6, 6);
  for (int i = 0; i < 6; ++i) a.insert(i, i) = (i == 3) ? -2.0 : 1.0 + i;
  a.makeCompressed();
  SparseCholesky solver;
  try {
    solver.factorize(a);
    FAIL() << "expected SolverError";
  } catch (const unfurl::SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("not positive definite at column 3 "), std::string::npos) << e.what();
  }
}

TEST_P(SparseCholeskyKinds, SolvesSeveralRightHandSidesAtOnce) {
  const SpMat a = gridLaplacian(16, 18, 0.25);
  Eigen::MatrixXd b(a.rows(), 3);
  for (int k = 0; k < 3; ++k) b.col(k) = testVector(a.rows(), 0.7 * k);
  SparseCholesky solver(GetParam());
  solver.factorize(lowerOf(a));
  const Eigen::MatrixXd x = solver.solve(b);
  ASSERT_EQ(x.rows(), a.rows());
  ASSERT_EQ(x.cols(), 3);
  Eigen::SimplicialLDLT<SpMat> reference(a);
  for (int k = 0; k < 3; ++k) {
    const Eigen::VectorXd expected = reference.solve(Eigen::VectorXd(b.col(k)));
    EXPECT_LT(relativeDifference(x.col(k), expected), 1e-10) << "column " << k;
    // Each column equals the single right-hand-side solve.
    EXPECT_LT(relativeDifference(x.col(k), solver.solve(Eigen::VectorXd(b.col(k)))), 1e-14);
  }
}

TEST(SparseCholesky, UncompressedInputAndFullSymmetricInputAreAccepted) {
  const SpMat a = gridLaplacian(9, 7, 1.0);
  SpMat uncompressed = lowerOf(a);
  uncompressed.uncompress();
  ASSERT_FALSE(uncompressed.isCompressed());
  const Eigen::VectorXd b = testVector(a.rows(), 0.3);
  Eigen::SimplicialLDLT<SpMat> reference(a);
  SparseCholesky s1;
  s1.factorize(uncompressed);
  EXPECT_LT(relativeDifference(s1.solve(b), reference.solve(b)), 1e-10);
  // Only the lower triangle is read: the full matrix gives the same solution.
  SparseCholesky s2;
  s2.factorize(a);
  EXPECT_LT(relativeDifference(s2.solve(b), reference.solve(b)), 1e-10);
}

TEST(SparseCholesky, MisuseThrowsSolverError) {
  SparseCholesky solver;
  const Eigen::VectorXd ones4 = Eigen::VectorXd::Ones(4);
  EXPECT_THROW(solver.solve(ones4), unfurl::SolverError);
  SpMat rectangular(4, 3);
  EXPECT_THROW(solver.analyze(rectangular), unfurl::SolverError);
  solver.factorize(lowerOf(gridLaplacian(2, 2, 1.0)));
  const Eigen::VectorXd ones5 = Eigen::VectorXd::Ones(5);
  EXPECT_THROW(solver.solve(ones5), unfurl::SolverError);
}

INSTANTIATE_TEST_SUITE_P(AllKinds, SparseCholeskyKinds,
                         ::testing::Values(FactorizationKind::Auto, FactorizationKind::Supernodal,
                                           FactorizationKind::Simplicial),
                         [](const ::testing::TestParamInfo<FactorizationKind>& info) {
                           switch (info.param) {
                             case FactorizationKind::Auto: return std::string("Auto");
                             case FactorizationKind::Supernodal: return std::string("Supernodal");
                             case FactorizationKind::Simplicial: return std::string("Simplicial");
                           }
                           return std::string("Unknown");
                         });

// Bytes CHOLMOD allocates (SuiteSparse's allocator counted) while `run` runs.
std::size_t g_cholmodBytes = 0;
void* (*g_countedMalloc)(size_t) = nullptr;
void* (*g_countedCalloc)(size_t, size_t) = nullptr;
void* (*g_countedRealloc)(void*, size_t) = nullptr;
template <typename Run>
std::size_t cholmodBytesAllocatedBy(Run&& run) {
  g_countedMalloc = SuiteSparse_config.malloc_func;
  g_countedCalloc = SuiteSparse_config.calloc_func;
  g_countedRealloc = SuiteSparse_config.realloc_func;
  SuiteSparse_config.malloc_func = [](size_t n) {
    g_cholmodBytes += n;
    return g_countedMalloc(n);
  };
  SuiteSparse_config.calloc_func = [](size_t n, size_t size) {
    g_cholmodBytes += n * size;
    return g_countedCalloc(n, size);
  };
  SuiteSparse_config.realloc_func = [](void* p, size_t n) {
    g_cholmodBytes += n;
    return g_countedRealloc(p, n);
  };
  g_cholmodBytes = 0;
  run();
  SuiteSparse_config.malloc_func = g_countedMalloc;
  SuiteSparse_config.calloc_func = g_countedCalloc;
  SuiteSparse_config.realloc_func = g_countedRealloc;
  return g_cholmodBytes;
}

// The point of reorder(): a supernodal factorization of a matrix in another order makes a permuted
// copy of it (two, one after the other, for a lower triangle); of the reordered one, none.
TEST(SparseCholesky, SupernodalFactorizationOfTheReorderedMatrixMakesNoCopyOfIt) {
  const SpMat lower = lowerOf(blockGrid(60, 50, 1.0));
  SparseCholesky plain(FactorizationKind::Supernodal), reordered(FactorizationKind::Supernodal);
  plain.analyze(lower, 2);
  reordered.analyze(lower, 2);
  const SpMat b = reordered.reorder(lower);
  const std::size_t copied = cholmodBytesAllocatedBy([&] { plain.factorize(lower); });
  const std::size_t inPlace = cholmodBytesAllocatedBy([&] { reordered.factorize(b); });
  const auto matrixBytes = std::size_t(lower.nonZeros()) * (sizeof(double) + sizeof(int));
  EXPECT_GE(copied, inPlace + 2 * matrixBytes) << copied << " vs " << inPlace << " bytes";
  EXPECT_GE(inPlace, sizeof(double) * reordered.factorNonzeros());  // the factor itself is counted
}

// CHOLMOD's blocks go through SuiteSparse's allocator, which the first SparseCholesky wraps so that
// large blocks are advised for huge pages: a block CHOLMOD allocates afterwards is marked.
TEST(SparseCholesky, CholmodsLargeBlocksAreAdvisedForHugePagesAfterTheFirstUse) {
  if (unfurl::transparentHugePageMode() != "madvise" || !unfurl::hugePageAdviceApplies()) {
    std::printf("[ skipped ] huge-page advice does not apply here (mode \"%s\", or UNFURL_HUGE_PAGES=0)\n",
                unfurl::transparentHugePageMode().c_str());
    return;
  }
  SparseCholesky chol;
  const SpMat a = gridLaplacian(12, 9, 1.0);
  chol.analyze(lowerOf(a));
  chol.factorize(lowerOf(a));
  const Eigen::VectorXd b = testVector(a.rows(), 0.3);
  EXPECT_LT((a * chol.solve(b) - b).cwiseAbs().maxCoeff(), 1e-10);

  cholmod_common common;
  ASSERT_TRUE(cholmod_start(&common));
  const std::size_t rows = std::size_t(2) << 20;  // 16 MiB of doubles
  cholmod_dense* dense = cholmod_allocate_dense(rows, 1, rows, CHOLMOD_REAL, &common);
  ASSERT_NE(dense, nullptr);
  constexpr std::uintptr_t kPage = std::uintptr_t(2) << 20;
  const auto first = (reinterpret_cast<std::uintptr_t>(dense->x) + kPage - 1) & ~(kPage - 1);
  EXPECT_TRUE(unfurl::test::advisedForHugePages(reinterpret_cast<const void*>(first)))
      << unfurl::test::vmFlagsAt(reinterpret_cast<const void*>(first));
  cholmod_free_dense(&dense, &common);
  cholmod_finish(&common);
}

}  // namespace
