// The ingest pipeline: crop, downsample, threshold, voxel size, statistics, atomic output, cancel.
// Sources are written here as NRRD (the readers have their own tests).

#include "unfurl/volume/ingest.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace unfurl::volume {
namespace {

constexpr int kW = 21, kH = 17, kD = 13;

std::uint16_t sourceValue(int x, int y, int z) { return std::uint16_t((x * 7 + y * 13 + z * 31) * 97 % 65536); }

// A little-endian uint16 NRRD with attached raw data.
std::filesystem::path writeNrrd(const test::TempDir& dir, const std::string& extra = "spacings: 7.91 7.91 7.91\n") {
  std::string text = "NRRD0004\ntype: uint16\ndimension: 3\nsizes: " + std::to_string(kW) + " " + std::to_string(kH) +
                     " " + std::to_string(kD) + "\nendian: little\nencoding: raw\n" + extra + "\n";
  for (int z = 0; z < kD; ++z) {
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) {
        const std::uint16_t v = sourceValue(x, y, z);
        text.push_back(char(v & 0xff));
        text.push_back(char(v >> 8));
      }
    }
  }
  const auto path = dir / "scan.nrrd";
  test::writeFile(path, text);
  return path;
}

TEST(Ingest, StoresEveryUint16VoxelExactly) {
  test::TempDir dir;
  SourceInfo info;
  const Volume v = ingestToVolume(writeNrrd(dir), {}, {}, &info);
  EXPECT_EQ(info.format, "nrrd");
  EXPECT_EQ(info.dims, (std::array<int, 3>{kW, kH, kD}));
  EXPECT_EQ(v.info().dims, info.dims);
  EXPECT_EQ(v.info().sourceDtype, "uint16");
  EXPECT_DOUBLE_EQ(v.info().voxelSizeUm, 7.91);
  for (int z = 0; z < kD; ++z) {
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x)
        ASSERT_EQ(v.voxel(x, y, z), float(sourceValue(x, y, z))) << x << " " << y << " " << z;
    }
  }
}

TEST(Ingest, CropKeepsTheSourceIndexSpace) {
  test::TempDir dir;
  IngestOptions options;
  options.crop = std::array<int, 6>{3, 4, 5, 10, 100, 9};  // clamped to the source in y
  const Volume v = ingestToVolume(writeNrrd(dir), options);
  EXPECT_EQ(v.info().indexMin, (std::array<int, 3>{3, 4, 5}));
  EXPECT_EQ(v.info().dims, (std::array<int, 3>{7, kH - 4, 4}));
  EXPECT_EQ(v.voxel(3, 4, 5), float(sourceValue(3, 4, 5)));
  EXPECT_EQ(v.voxel(9, kH - 1, 8), float(sourceValue(9, kH - 1, 8)));
  EXPECT_EQ(v.voxel(10, 5, 6), 0.0f);  // outside the crop
  EXPECT_EQ(v.voxel(5, 5, 4), 0.0f);
  options.crop = std::array<int, 6>{30, 0, 0, 40, 5, 5};
  test::expectError([&] { ingestToVolume(dir / "scan.nrrd", options); }, Status::InvalidInput,
                    {"scan.nrrd", "crop box", "misses the volume"});
}

TEST(Ingest, DownsampleAveragesBlocksIncludingPartialEdgeBlocks) {
  test::TempDir dir;
  for (int d : {2, 4}) {
    IngestOptions options;
    options.downsample = d;
    const Volume v = ingestToVolume(writeNrrd(dir), options);
    const std::array<int, 3> dims{(kW + d - 1) / d, (kH + d - 1) / d, (kD + d - 1) / d};
    EXPECT_EQ(v.info().dims, dims);
    EXPECT_DOUBLE_EQ(v.info().voxelSizeUm, 7.91 * d);
    EXPECT_EQ(v.info().sourceDtype, "float32");
    for (int oz = 0; oz < dims[2]; ++oz) {
      for (int oy = 0; oy < dims[1]; ++oy) {
        for (int ox = 0; ox < dims[0]; ++ox) {
          double sum = 0.0;
          int n = 0;
          for (int z = oz * d; z < std::min(kD, oz * d + d); ++z) {
            for (int y = oy * d; y < std::min(kH, oy * d + d); ++y) {
              for (int x = ox * d; x < std::min(kW, ox * d + d); ++x, ++n) sum += sourceValue(x, y, z);
            }
          }
          ASSERT_FLOAT_EQ(v.voxel(ox, oy, oz), float(sum / n)) << d << ": " << ox << " " << oy << " " << oz;
        }
      }
    }
  }
  IngestOptions bad;
  bad.downsample = 3;
  test::expectError([&] { ingestToVolume(dir / "scan.nrrd", bad); }, Status::InvalidInput, {"downsample", "3"});
}

TEST(Ingest, ThresholdLeavesAirInactive) {
  test::TempDir dir;
  IngestOptions options;
  options.threshold = 30000.0f;
  const Volume v = ingestToVolume(writeNrrd(dir), options);
  std::uint64_t above = 0;
  for (int z = 0; z < kD; ++z) {
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) above += sourceValue(x, y, z) >= 30000 ? 1 : 0;
    }
  }
  EXPECT_EQ(v.info().activeVoxels, above);
  EXPECT_EQ(v.info().stats->count, above);
  EXPECT_GE(v.info().stats->min, 30000.0);
}

TEST(Ingest, VoxelSizeComesFromTheSourceTheOptionOrDefaultsWithAWarning) {
  test::TempDir dir;
  IngestOptions options;
  options.voxelSizeUm = 3.24;
  EXPECT_DOUBLE_EQ(ingestToVolume(writeNrrd(dir), options).info().voxelSizeUm, 3.24);
  const auto path = writeNrrd(dir, "");
  const IngestResult r = ingest(path, dir / "v.vdb");
  EXPECT_DOUBLE_EQ(r.volume.voxelSizeUm, 1.0);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.back().find("no voxel size"), std::string::npos);
}

TEST(Ingest, WritesTheVolumeWithStatisticsAndRefusesHalfFor16BitData) {
  test::TempDir dir;
  const IngestResult r = ingest(writeNrrd(dir), dir / "scan.vdb");
  EXPECT_EQ(r.slicesRead, kD);
  EXPECT_GE(r.seconds, 0.0);
  const Volume back = openVolume(dir / "scan.vdb");
  EXPECT_EQ(back.info().dims, (std::array<int, 3>{kW, kH, kD}));
  EXPECT_EQ(back.voxel(20, 16, 12), float(sourceValue(20, 16, 12)));
  ASSERT_TRUE(back.info().stats);
  EXPECT_EQ(back.info().stats->count, std::uint64_t(kW) * kH * kD);
  EXPECT_NE(back.info().source.find("scan.nrrd"), std::string::npos);
  IngestOptions half;
  half.write.saveAsHalf = true;
  test::expectError([&] { ingest(dir / "scan.nrrd", dir / "half.vdb", half); }, Status::InvalidInput,
                    {"half", "uint16"});
  EXPECT_FALSE(std::filesystem::exists(dir / "half.vdb"));
}

TEST(Ingest, CancelledIngestLeavesNothing) {
  test::TempDir dir;
  const auto source = writeNrrd(dir);
  int calls = 0;
  const Progress progress([&](double, std::string_view) { return ++calls < 5; });
  test::expectError([&] { ingest(source, dir / "out.vdb", {}, progress); }, Status::Cancelled, {});
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    EXPECT_EQ(entry.path().filename(), "scan.nrrd") << "left behind: " << entry.path();
  }
}

}  // namespace
}  // namespace unfurl::volume
