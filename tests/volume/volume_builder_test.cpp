// VolumeBuilder: extent, thresholds and the intensity statistics it records.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "test_support.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::volume {
namespace {

// Nearest-rank percentile of a sorted sample.
double nearestRank(const std::vector<float>& sorted, double percent) {
  const auto rank = std::max<std::size_t>(1, std::size_t(std::ceil(percent / 100.0 * double(sorted.size()))));
  return sorted[rank - 1];
}

Volume buildFrom(const std::vector<float>& values, int nx, int ny, int nz, const BuildOptions& options = {}) {
  VolumeBuilder builder(nx, ny, options);
  for (int z = 0; z < nz; ++z) builder.addSlice(z, values.data() + std::size_t(z) * nx * ny);
  return builder.finish();
}

TEST(VolumeBuilder, RecordsExactPercentilesOfIntegerData) {
  const int nx = 30, ny = 20, nz = 10;
  std::mt19937 rng(7);
  std::gamma_distribution<double> gamma(2.0, 9000.0);
  std::vector<float> values(std::size_t(nx) * ny * nz);
  for (float& v : values) v = float(std::min(65535.0, std::round(gamma(rng))));
  values[5] = 65535.0f;
  const Volume volume = buildFrom(values, nx, ny, nz);
  ASSERT_TRUE(volume.info().stats);
  const IntensityStats& s = *volume.info().stats;
  std::vector<float> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(s.count, values.size());
  EXPECT_EQ(s.min, sorted.front());
  EXPECT_EQ(s.max, 65535.0);
  for (std::size_t i = 0; i < s.percentiles.size(); ++i) {
    EXPECT_EQ(s.percentiles[i], nearestRank(sorted, IntensityStats::kPercentileLevels[i]))
        << IntensityStats::kPercentileLevels[i];
  }
  double mean = 0.0;
  for (float v : values) mean += v;
  EXPECT_NEAR(s.mean, mean / double(values.size()), 1e-6 * s.mean);
}

TEST(VolumeBuilder, RecordsPercentilesOfFloatDataWithinTheBinWidth) {
  const int nx = 25, ny = 25, nz = 8;
  std::mt19937 rng(8);
  std::normal_distribution<double> normal(0.0, 3.0);
  std::vector<float> values(std::size_t(nx) * ny * nz);
  for (float& v : values) v = float(normal(rng));
  const Volume volume = buildFrom(values, nx, ny, nz);
  const IntensityStats& s = *volume.info().stats;
  std::vector<float> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t i = 0; i < s.percentiles.size(); ++i) {
    const double expected = nearestRank(sorted, IntensityStats::kPercentileLevels[i]);
    EXPECT_NEAR(s.percentiles[i], expected, std::fabs(expected) / 128.0) << IntensityStats::kPercentileLevels[i];
  }
}

TEST(VolumeBuilder, ThresholdLeavesAirInactiveAndRecordsTheExtent) {
  const int nx = 20, ny = 18, nz = 12;
  std::vector<float> values(std::size_t(nx) * ny * nz, 0.0f);
  std::size_t solid = 0;
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y) {
      for (int x = 0; x < nx; ++x) {
        if (x > 4 && x < 9 && y > 2) {
          values[(std::size_t(z) * ny + y) * nx + x] = 1000.0f + float(x);
          ++solid;
        }
      }
    }
  }
  BuildOptions options;
  options.threshold = 1.0f;
  options.indexMin = {100, -20, 5};
  options.voxelSizeUm = 3.24;
  options.sourceDtype = "uint16";
  options.source = "test";
  const Volume volume = buildFrom(values, nx, ny, nz, options);
  const VolumeInfo& info = volume.info();
  EXPECT_EQ(info.activeVoxels, solid);
  EXPECT_EQ(info.stats->count, solid);
  EXPECT_EQ(info.stats->min, 1005.0);
  EXPECT_EQ(info.dims, (std::array<int, 3>{nx, ny, nz}));  // the source extent, not the active box
  EXPECT_EQ(info.indexMin, (std::array<int, 3>{100, -20, 5}));
  EXPECT_EQ(info.voxelSizeUm, 3.24);
  EXPECT_TRUE(info.voxelSizeFromMetadata);
  EXPECT_EQ(info.sourceDtype, "uint16");
  EXPECT_EQ(info.source, "test");
  EXPECT_EQ(info.gridName, "intensity");
  EXPECT_EQ(volume.voxel(106, -10, 8), 1006.0f);
  EXPECT_EQ(volume.voxel(101, -10, 8), 0.0f);
  const Box3d bounds = volume.indexBounds();
  EXPECT_EQ(bounds.min.x, 100.0);
  EXPECT_EQ(bounds.max.z, 5.0 + nz - 1);
}

TEST(VolumeBuilder, RejectsBadSizesAndOutOfOrderSlices) {
  test::expectError([] { VolumeBuilder(0, 5, {}); }, Status::InvalidInput, {"slice size"});
  BuildOptions bad;
  bad.voxelSizeUm = -1.0;
  test::expectError([&] { VolumeBuilder(5, 5, bad); }, Status::InvalidInput, {"voxel size"});
  VolumeBuilder builder(2, 2, {});
  const float slice[4] = {1, 2, 3, 4};
  builder.addSlice(3, slice);
  test::expectError([&] { builder.addSlice(3, slice); }, Status::Internal, {"must increase"});
  const Volume v = builder.finish();
  EXPECT_EQ(v.info().dims[2], 4);
  test::expectError([&] { builder.finish(); }, Status::Internal, {"twice"});
}

}  // namespace
}  // namespace unfurl::volume
