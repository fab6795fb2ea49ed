// FlattenOptions::blasThreads: the scoped setter restores what it found, the count is reported,
// and the result does not depend on it beyond the BLAS's rounding (the same count: the same bits).
#include "blas_threads.hpp"

#include <dlfcn.h>
#include <gtest/gtest.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "sparse_cholesky.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/phantom/sheet.hpp"

namespace {

using namespace unfurl;
using flatten::detail::blasLibrary;
using flatten::detail::ScopedBlasRequest;
using flatten::detail::ScopedBlasThreads;

/// OpenBLAS's own thread functions, looked up as the library does; null without OpenBLAS.
struct OpenBlas {
  using Get = int (*)();
  using Set = void (*)(int);
  Get get = reinterpret_cast<Get>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  Set set = reinterpret_cast<Set>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  bool threaded() const { return get && set && blasLibrary().name != "openblas-serial"; }
};

#define SKIP_WITHOUT_THREADED_OPENBLAS(blas) \
  if (!(blas).threaded())                    \
  GTEST_SKIP() << "no threaded OpenBLAS in this process (BLAS detected: " << blasLibrary().name << ")"

/// shift·I + the 7-point Laplacian of an n³ grid, lower triangle: its supernodal factor has dense
/// fronts of n² columns, large enough for OpenBLAS to thread its kernels.
Eigen::SparseMatrix<double> gridLaplacian3dLower(int n, double shift) {
  std::vector<Eigen::Triplet<double>> t;
  const auto id = [n](int i, int j, int k) { return (k * n + j) * n + i; };
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        t.emplace_back(id(i, j, k), id(i, j, k), 6.0 + shift);
        if (i + 1 < n) t.emplace_back(id(i + 1, j, k), id(i, j, k), -1.0);
        if (j + 1 < n) t.emplace_back(id(i, j + 1, k), id(i, j, k), -1.0);
        if (k + 1 < n) t.emplace_back(id(i, j, k + 1), id(i, j, k), -1.0);
      }
  Eigen::SparseMatrix<double> lower(n * n * n, n * n * n);
  lower.setFromTriplets(t.begin(), t.end());
  lower.makeCompressed();
  return lower;
}

TEST(BlasThreads, TheBlasBehindCholmodIsRecognized) {
  const OpenBlas openBlas;
  if (dlsym(RTLD_DEFAULT, "openblas_get_config")) {
    EXPECT_EQ(blasLibrary().name.rfind("openblas", 0), 0u) << blasLibrary().name;
    EXPECT_TRUE(blasLibrary().optimized);
    EXPECT_EQ(blasLibrary().controllable, openBlas.threaded());
  } else {
    EXPECT_NE(blasLibrary().name.rfind("openblas", 0), 0u) << blasLibrary().name;
  }
  if (!blasLibrary().controllable) EXPECT_EQ(flatten::detail::blasThreadCount(), 0);
}

TEST(BlasThreads, ScopedSetterSetsTheCountAndRestoresThePreviousOne) {
  const OpenBlas blas;
  SKIP_WITHOUT_THREADED_OPENBLAS(blas);
  const int embedder = blas.get();
  for (const int outside : {1, 2}) {
    blas.set(outside);
    ASSERT_EQ(blas.get(), outside);
    {
      const ScopedBlasThreads scoped(3 - outside);
      EXPECT_EQ(scoped.threads(), 3 - outside);
      EXPECT_EQ(blas.get(), 3 - outside);
      EXPECT_EQ(flatten::detail::blasThreadCount(), 3 - outside);
      {
        const ScopedBlasThreads nested(outside);
        EXPECT_EQ(blas.get(), outside);
      }
      EXPECT_EQ(blas.get(), 3 - outside);  // the nested scope restores its outer one's count
    }
    EXPECT_EQ(blas.get(), outside);
    for (const int none : {0, -1}) {  // not a count: nothing changes
      const ScopedBlasThreads scoped(none);
      EXPECT_EQ(scoped.threads(), 0);
      EXPECT_EQ(blas.get(), outside);
    }
  }
  blas.set(embedder);
}

// Scopes on two threads that end in the order they began (not nested): the count stays while
// the other thread's scope is open, and the last one out restores the count from before.
TEST(BlasThreads, ConcurrentScopesKeepTheCountUntilTheLastEnds) {
  const OpenBlas blas;
  SKIP_WITHOUT_THREADED_OPENBLAS(blas);
  const int embedder = blas.get();
  blas.set(2);
  std::mutex mutex;
  std::condition_variable changed;
  int stage = 0;  // 1: the other thread's scope is open; 2: this thread's scope ended
  const auto waitFor = [&](int s) {
    std::unique_lock<std::mutex> lock(mutex);
    changed.wait(lock, [&] { return stage >= s; });
  };
  const auto advance = [&](int s) {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      stage = s;
    }
    changed.notify_all();
  };
  int duringOther = 0;
  std::thread other;
  {
    const ScopedBlasThreads first(1);
    other = std::thread([&] {
      const ScopedBlasThreads second(1);
      advance(1);
      waitFor(2);
      duringOther = blas.get();  // after the first scope ended
    });
    waitFor(1);
  }
  advance(2);
  other.join();
  EXPECT_EQ(duringOther, 1);
  EXPECT_EQ(blas.get(), 2);
  blas.set(embedder);
}

// One thread also keeps OpenMP regions (CHOLMOD's own loops) on the calling thread; restored after.
TEST(BlasThreads, OneThreadAlsoSerializesOpenMpRegionsForItsScopeOnly) {
  const OpenBlas blas;
  SKIP_WITHOUT_THREADED_OPENBLAS(blas);
  using Get = int (*)();
  const auto levels = reinterpret_cast<Get>(dlsym(RTLD_DEFAULT, "omp_get_max_active_levels"));
  if (!levels) GTEST_SKIP() << "no OpenMP runtime in this process";
  const int before = levels();
  ASSERT_GT(before, 0);
  {
    const ScopedBlasThreads two(2);
    EXPECT_EQ(levels(), before);
    {
      const ScopedBlasThreads one(1);
      EXPECT_EQ(levels(), 0);
      {
        const ScopedBlasThreads nested(1);
        EXPECT_EQ(levels(), 0);
      }
      EXPECT_EQ(levels(), 0);
    }
    EXPECT_EQ(levels(), before);
  }
  EXPECT_EQ(levels(), before);
}

TEST(BlasThreads, AutomaticIsOneAndExplicitCountsAreKept) {
  if (!blasLibrary().controllable) {
    EXPECT_EQ(flatten::detail::resolveBlasThreads(0), 0);
    EXPECT_EQ(flatten::detail::resolveBlasThreads(2), 0);
    GTEST_SKIP() << "the BLAS (" << blasLibrary().name << ") has no thread control: every count resolves to 0";
  }
  EXPECT_EQ(flatten::detail::resolveBlasThreads(0), 1);
  EXPECT_EQ(flatten::detail::resolveBlasThreads(3), 3);
  EXPECT_EQ(flatten::detail::resolveBlasThreads(-1), 0);  // leave the BLAS alone
}

// The supernodal factorization and solve run their dense blocks in the BLAS. OpenBLAS's threaded
// kernels sum in another order than its serial ones (0.3.21: the solutions differ by ~1e-15
// relative), so a count gives the same bits on every run, and 1 and 2 threads agree to rounding.
// The embedder's count is back after each call.
TEST(BlasThreads, SupernodalSolveIsReproduciblePerCountAndRestoresTheCount) {
  const OpenBlas blas;
  SKIP_WITHOUT_THREADED_OPENBLAS(blas);
  const int embedder = blas.get();
  const Eigen::SparseMatrix<double> lower = gridLaplacian3dLower(26, 0.5);
  Eigen::MatrixXd b(lower.rows(), 2);
  for (Eigen::Index i = 0; i < b.rows(); ++i) b(i, 0) = std::sin(0.37 * double(i)), b(i, 1) = double(i % 11) - 5.0;
  const std::vector<int> counts = {1, 2, 1, 2};
  std::vector<Eigen::MatrixXd> solutions;
  for (const int threads : counts) {
    blas.set(3 - threads);  // the "embedding application's" count differs from the request
    const ScopedBlasRequest request(threads);
    flatten::detail::SparseCholesky cholesky(flatten::detail::FactorizationKind::Supernodal);
    cholesky.factorize(lower);
    ASSERT_TRUE(cholesky.supernodal());
    EXPECT_EQ(cholesky.blasThreads(), threads);
    EXPECT_EQ(blas.get(), 3 - threads);
    solutions.push_back(cholesky.solve(b));
    EXPECT_EQ(blas.get(), 3 - threads);
    EXPECT_EQ(request.used(), threads);
  }
  blas.set(embedder);
  const double residual = (lower.selfadjointView<Eigen::Lower>() * solutions[0] - b).cwiseAbs().maxCoeff();
  EXPECT_LT(residual, 1e-10);
  for (std::size_t k = 1; k < solutions.size(); ++k) {
    ASSERT_EQ(solutions[k].size(), solutions[0].size());
    const std::size_t same = counts[k] == counts[0] ? 0 : 1;  // the earlier run with this count
    EXPECT_EQ(0, std::memcmp(solutions[same].data(), solutions[k].data(), sizeof(double) * solutions[0].size()))
        << "run " << k << " (" << counts[k] << " threads) is not reproducible";
    EXPECT_LT((solutions[k] - solutions[0]).cwiseAbs().maxCoeff(), 1e-13 * solutions[0].cwiseAbs().maxCoeff());
  }
}

segment::Mesh scrollSheet(double faces) {
  // As bench/flatten_bench.cpp makes its sheets: 1.5 turns with 1.5-voxel bumps.
  phantom::SpiralSheetParams params;
  params.turns = 1.5;
  params.bumpAmplitude = 1.5;
  const phantom::SpiralSheet sheet(params);
  const double aspect = sheet.length() / params.height;
  const int rows = int(std::sqrt(faces / (2.0 * aspect))) + 1, columns = int(faces / (2.0 * (rows - 1))) + 1;
  return phantom::makeSheetMesh(sheet, 0.0, sheet.length(), 0.0, params.height, columns, rows);
}

double largestDistance(const std::vector<Vec2d>& a, const std::vector<Vec2d>& b) {
  double d = 0.0;
  for (std::size_t v = 0; v < a.size(); ++v) d = std::max(d, norm(a[v] - b[v]));
  return d;
}

// The setting is reported; automatic (1) and −1 (the BLAS left alone: 0) too; −2 is refused. A
// 10 k-face sheet: its factorizations are simplicial, which do not call the BLAS.
TEST(FlattenBlasThreads, TheSettingAndTheBlasAreReported) {
  const segment::Mesh mesh = scrollSheet(1.0e4);
  const bool controllable = blasLibrary().controllable;
  std::vector<flatten::FlattenResult> results;
  for (const int threads : {1, 2, 0, -1}) {
    flatten::FlattenOptions options;
    options.blasThreads = threads;
    results.push_back(flatten::flatten(mesh, options));
    const flatten::FlattenResult& r = results.back();
    EXPECT_EQ(r.blasLibrary, blasLibrary().name);
    EXPECT_EQ(r.usedMethod, flatten::Method::AbfPlusPlus);
    const int expected = !controllable || threads < 0 ? 0 : threads > 0 ? threads : 1;
    EXPECT_EQ(r.blasThreads, expected) << "blasThreads = " << threads;
    // Simplicial factorizations do not call the BLAS: the map is the same to the bit.
    EXPECT_EQ(0, std::memcmp(results[0].map.uv.data(), r.map.uv.data(), sizeof(Vec2d) * r.map.uv.size()));
  }
  flatten::FlattenOptions bad;
  bad.blasThreads = -2;
  EXPECT_THROW(flatten::flatten(mesh, bad), InvalidInputError);
}

// ABF++ on the bench's 100 k-face sheet, whose reduced systems CHOLMOD factors supernodally with
// an optimized BLAS (177 flops per entry of L, sparse_cholesky.cpp): each count reproduces its map
// to the bit; 1 and 2 threads differ by the BLAS's rounding only (measured: 1.8e-6 voxels on a
// 1050-voxel map, after the Newton iterations and the reconstruction).
TEST(FlattenBlasThreads, SupernodalAbfPlusPlusMapIsReproduciblePerCountAndAgreesAcrossCounts) {
  const segment::Mesh mesh = scrollSheet(1.0e5);
  ASSERT_GT(mesh.faceCount(), 95000u);
  const std::vector<int> counts = {1, 2, 1};
  std::vector<flatten::FlattenResult> results;
  for (const int threads : counts) {
    flatten::FlattenOptions options;
    options.blasThreads = threads;
    results.push_back(flatten::flatten(mesh, options));
    EXPECT_EQ(results.back().blasThreads, blasLibrary().controllable ? threads : 0);
    EXPECT_EQ(results.back().usedMethod, flatten::Method::AbfPlusPlus);
  }
  const std::vector<Vec2d>& uv = results[0].map.uv;
  const double extent =
      std::max(results[0].map.max.x - results[0].map.min.x, results[0].map.max.y - results[0].map.min.y);
  EXPECT_EQ(0, std::memcmp(uv.data(), results[2].map.uv.data(), sizeof(Vec2d) * uv.size())) << "1 thread, twice";
  EXPECT_LT(largestDistance(uv, results[1].map.uv), 1e-7 * extent) << "1 and 2 threads";
  EXPECT_EQ(results[1].iterations, results[0].iterations);
  EXPECT_NEAR(results[1].energy, results[0].energy, 1e-12 * results[0].energy);
}

}  // namespace
