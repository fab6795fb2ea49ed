// Samplers: known answers on analytic fields, cache-independence and thread-independence.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <random>
#include <thread>
#include <vector>

#include "test_support.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::volume {
namespace {

Volume makeField(int nx, int ny, int nz, const std::function<double(int, int, int)>& f, BuildOptions options = {}) {
  VolumeBuilder builder(nx, ny, options);
  std::vector<float> slice(std::size_t(nx) * ny);
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y) {
      for (int x = 0; x < nx; ++x) {
        slice[std::size_t(y) * nx + x] =
            float(f(x + options.indexMin[0], y + options.indexMin[1], z + options.indexMin[2]));
      }
    }
    builder.addSlice(z, slice.data());
  }
  return builder.finish();
}

std::vector<Vec3d> randomPoints(int count, Vec3d lo, Vec3d hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3d> points;
  for (int i = 0; i < count; ++i) {
    points.push_back({lo.x + (hi.x - lo.x) * u(rng), lo.y + (hi.y - lo.y) * u(rng), lo.z + (hi.z - lo.z) * u(rng)});
  }
  return points;
}

double multilinear(double x, double y, double z) {
  return 100.0 + 3.0 * x + 2.0 * y - z + 0.05 * x * y - 0.02 * y * z + 0.01 * x * z + 0.001 * x * y * z;
}

double quadratic(double x, double y, double z) {
  return 3.0 + 0.1 * x * x + 0.05 * y * y - 0.025 * z * z + 0.02 * x * y - 0.03 * y * z + x - 2.0 * z;
}

TEST(Sampler, TrilinearIsExactOnMultilinearFields) {
  // Across leaf boundaries and a negative index origin.
  BuildOptions options;
  options.indexMin = {-9, 3, -17};
  const Volume volume = makeField(40, 36, 30, multilinear, options);
  Sampler sampler = volume.sampler(Interpolation::Trilinear);
  for (const Vec3d& p : randomPoints(4000, {-9, 3, -17}, {29.999, 37.999, 11.999}, 1)) {
    const double expected = multilinear(p.x, p.y, p.z);
    EXPECT_NEAR(sampler.sampleIndex(p), expected, 2e-6 * std::fabs(expected) + 1e-4) << p.x << " " << p.y << " " << p.z;
  }
  EXPECT_LT(sampler.stats().uncachedSamples, sampler.stats().samples);
}

TEST(Sampler, TricubicIsExactOnQuadraticFields) {
  const Volume volume = makeField(34, 30, 28, quadratic);
  Sampler sampler = volume.sampler(Interpolation::Tricubic);
  // Catmull-Rom needs one voxel below and two above floor(p).
  for (const Vec3d& p : randomPoints(4000, {1, 1, 1}, {30.999, 26.999, 24.999}, 2)) {
    const double expected = quadratic(p.x, p.y, p.z);
    EXPECT_NEAR(sampler.sampleIndex(p), expected, 1e-5 * std::fabs(expected) + 2e-4) << p.x << " " << p.y << " " << p.z;
  }
}

TEST(Sampler, TricubicInterpolatesVoxelValuesAndIsNotTrilinear) {
  auto cubic = [](double x, double y, double z) { return 0.01 * x * x * x - 0.02 * y * y * z + z; };
  const Volume volume = makeField(20, 20, 20, cubic);
  Sampler s = volume.sampler(Interpolation::Tricubic);
  EXPECT_NEAR(s.sampleIndex({7, 9, 11}), cubic(7, 9, 11), 1e-4);  // interpolating at voxel centres
  // Between voxels a cubic differs from its trilinear interpolation; Catmull-Rom gets closer.
  const Vec3d p{7.5, 9.5, 11.5};
  const double truth = cubic(p.x, p.y, p.z);
  const double cubicError = std::fabs(s.sampleIndex(p) - truth);
  const double linearError = std::fabs(volume.sampleIndex(p, Interpolation::Trilinear) - truth);
  EXPECT_LT(cubicError, 0.2 * linearError);
}

TEST(Sampler, NearestReturnsTheClosestVoxel) {
  auto f = [](int x, int y, int z) { return double(x + 100 * y + 10000 * z); };
  const Volume volume = makeField(12, 12, 12, f);
  Sampler s = volume.sampler(Interpolation::Nearest);
  EXPECT_EQ(s.sampleIndex({3.49, 4.51, 5.0}), f(3, 5, 5));
  EXPECT_EQ(s.sampleIndex({7.5, 0.2, 10.7}), f(8, 0, 11));  // halves round up
  EXPECT_EQ(volume.voxel(11, 11, 11), f(11, 11, 11));
}

TEST(Sampler, CachedAndUncachedSamplesAreBitIdentical) {
  const Volume volume =
      makeField(50, 45, 40, [](int x, int y, int z) { return std::sin(0.3 * x) * y + std::cos(0.2 * z) * 7.0; });
  for (Interpolation interp : {Interpolation::Nearest, Interpolation::Trilinear, Interpolation::Tricubic}) {
    Sampler cached = volume.sampler(interp);
    Sampler tiny = volume.sampler(interp, {1});  // thrashes: every brick evicted
    Sampler uncached = volume.sampler(interp, {0});
    // Lines (bricks get built and reused) and random points, including outside the volume.
    std::vector<Vec3d> points;
    for (int line = 0; line < 40; ++line) {
      for (int i = 0; i < 65; ++i) points.push_back({3.3 + line * 1.1, 4.7 + i * 0.6, 2.1 + i * 0.55});
    }
    for (const Vec3d& p : randomPoints(3000, {-5, -5, -5}, {55, 50, 45}, 3)) points.push_back(p);
    for (const Vec3d& p : points) {
      const float a = cached.sampleIndex(p), b = tiny.sampleIndex(p), c = uncached.sampleIndex(p);
      ASSERT_EQ(std::memcmp(&a, &c, sizeof a), 0) << interpolationName(interp) << " " << a << " vs " << c;
      ASSERT_EQ(std::memcmp(&b, &c, sizeof b), 0) << interpolationName(interp);
    }
    EXPECT_GT(cached.stats().brickBuilds, 0u);
    EXPECT_EQ(uncached.stats().brickBuilds, 0u);
  }
}

TEST(Sampler, BuildsBricksForNeighbouringLinesButNotForScatteredPoints) {
  const Volume volume = makeField(96, 96, 96, [](int x, int y, int z) { return double(x + y + z); });
  // Neighbouring pixels' lines along a normal (the rendering pattern): served from bricks, each
  // built about once.
  Sampler render = volume.sampler(Interpolation::Trilinear);
  std::vector<float> line(65);
  for (int v = 0; v < 48; ++v) {
    for (int u = 0; u < 48; ++u) render.sampleLine({10.0 + u, 10.0 + v, 8.0}, {0.1, 0.2, 0.97}, 65, line.data());
  }
  const Sampler::Stats r = render.stats();
  EXPECT_GT(r.samples - r.uncachedSamples, r.samples * 95 / 100);
  EXPECT_LE(r.brickBuilds, 80u);  // the sweep touches 4 × 4 × 5 bricks of 16³
  // Scattered points over 32³ bricks' worth of space: the cache is bypassed.
  Sampler scattered = volume.sampler(Interpolation::Trilinear);
  for (const Vec3d& p : randomPoints(20000, {0, 0, 0}, {511, 511, 511}, 6)) scattered.sampleIndex(p);
  EXPECT_LT(scattered.stats().brickBuilds, 5u);
}

TEST(Sampler, SamplersOnSeveralThreadsGiveIdenticalResults) {
  const Volume volume =
      makeField(64, 64, 64, [](int x, int y, int z) { return double((x * 7 + y * 13 + z * 31) % 1000); });
  const auto points = randomPoints(20000, {0, 0, 0}, {63, 63, 63}, 4);
  auto run = [&](std::vector<float>& out) {
    Sampler s = volume.sampler(Interpolation::Tricubic);
    out.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) out[i] = s.sampleIndex(points[i]);
  };
  std::vector<float> reference;
  run(reference);
  std::vector<std::vector<float>> results(4);
  std::vector<std::thread> threads;
  for (auto& r : results) threads.emplace_back(run, std::ref(r));
  for (auto& t : threads) t.join();
  for (const auto& r : results) EXPECT_EQ(r, reference);
}

TEST(Sampler, OutOfBoundsInactiveAndNonFiniteVoxelsReadAsBackground) {
  BuildOptions options;
  options.threshold = 10.0f;  // voxels below 10 stay inactive
  options.background = 0.0f;
  const Volume volume = makeField(
      16, 16, 16,
      [](int x, int, int) {
        if (x == 3) return std::nan("");
        if (x == 4) return double(INFINITY);
        return x < 8 ? 5.0 : 50.0;
      },
      options);
  EXPECT_EQ(volume.voxel(2, 5, 5), 0.0f);   // inactive
  EXPECT_EQ(volume.voxel(3, 5, 5), 0.0f);   // NaN
  EXPECT_EQ(volume.voxel(4, 5, 5), 0.0f);   // inf
  EXPECT_EQ(volume.voxel(9, 5, 5), 50.0f);  // active
  EXPECT_EQ(volume.voxel(100, 5, 5), 0.0f);
  EXPECT_EQ(volume.voxel(-1, 5, 5), 0.0f);
  for (Interpolation interp : {Interpolation::Nearest, Interpolation::Trilinear, Interpolation::Tricubic}) {
    Sampler s = volume.sampler(interp);
    for (const Vec3d& p : randomPoints(2000, {-4, -4, -4}, {20, 20, 20}, 5))
      EXPECT_TRUE(std::isfinite(s.sampleIndex(p)));
    EXPECT_EQ(s.sampleIndex({NAN, 1, 1}), 0.0f);
    EXPECT_EQ(s.sampleIndex({1e30, 1, 1}), 0.0f);
    EXPECT_EQ(s.sampleIndex({-1e12, 1, 1}), 0.0f);
    EXPECT_EQ(s.sampleIndex({40, 40, 40}), 0.0f);
  }
  // Trilinear between an inactive (background 0) voxel and an active one.
  EXPECT_FLOAT_EQ(volume.sampleIndex({7.5, 5, 5}), 25.0f);
}

TEST(Sampler, WorldCoordinatesFollowTheVoxelSize) {
  BuildOptions options;
  options.voxelSizeUm = 7.91;
  const Volume volume = makeField(
      20, 20, 20, [](int x, int y, int z) { return multilinear(x, y, z); }, options);
  const Vec3d p{5.25, 6.5, 7.75};
  const Vec3d w = volume.indexToWorld(p);
  EXPECT_NEAR(w.x, 5.25 * 7.91, 1e-9);
  const Vec3d back = volume.worldToIndex(w);
  EXPECT_NEAR(back.z, p.z, 1e-12);
  Sampler s = volume.sampler();
  EXPECT_FLOAT_EQ(s.sampleWorld(w), s.sampleIndex(p));
  EXPECT_FLOAT_EQ(volume.sampleWorld(w), volume.sampleIndex(p));
}

TEST(Sampler, SampleLineEqualsPointSamples) {
  const Volume volume = makeField(30, 30, 30, [](int x, int y, int z) { return double(x * y - z); });
  Sampler a = volume.sampler(), b = volume.sampler();
  std::vector<float> line(65);
  const Vec3d start{2.2, 3.3, 1.1}, step{0.3, 0.2, 0.4};
  a.sampleLine(start, step, 65, line.data());
  for (int i = 0; i < 65; ++i) EXPECT_EQ(line[i], b.sampleIndex(start + step * double(i)));
}

TEST(Sampler, EmptyVolumeSamplesZero) {
  const Volume volume;
  EXPECT_EQ(volume.info().dims[0], 0);
  EXPECT_TRUE(volume.indexBounds().empty());
  EXPECT_EQ(volume.sampleIndex({1, 2, 3}), 0.0f);
  Sampler s = volume.sampler(Interpolation::Tricubic);
  EXPECT_EQ(s.sampleIndex({1, 2, 3}), 0.0f);
}

TEST(Sampler, InterpolationNamesRoundTrip) {
  for (Interpolation i : {Interpolation::Nearest, Interpolation::Trilinear, Interpolation::Tricubic}) {
    EXPECT_EQ(parseInterpolation(interpolationName(i)), i);
  }
  test::expectError([] { parseInterpolation("bicubic"); }, Status::InvalidInput, {"bicubic", "trilinear"});
  test::expectError([] { Volume().sampler(Interpolation::Trilinear, {-1}); }, Status::InvalidInput, {"cacheBricks"});
}

}  // namespace
}  // namespace unfurl::volume
