// makePhantomVolume: the phantom as a Volume — ink where the ground truth says, sampled through the
// public sampler, the metadata it records, and a round trip through a .vdb file.

#include "unfurl/phantom/phantom_volume.hpp"

#include <gtest/gtest.h>

#include "phantom_fixtures.hpp"
#include "test_support.hpp"

namespace unfurl::phantom {
using namespace volume;
namespace {

// 3-voxel strokes: their middle pixels have all-ink neighbourhoods.
PhantomVolumeParams smallParams() { return test::smallPhantomParams(1.5, 30.0, 90.0, 100.0, 3.0, 3.0, 5.0); }

TEST(PhantomVolume, InkIsWhereTheGroundTruthImageSays) {
  const PhantomVolumeParams params = smallParams();
  const PhantomVolume phantom = makePhantomVolume(params);
  const phantom::SpiralSheet sheet(params.sheet);
  const Image8& ink = phantom.inkImage;
  ASSERT_EQ(ink.width(), int(std::ceil(sheet.length())));
  ASSERT_EQ(ink.height(), int(std::ceil(params.sheet.height)));
  // Sample the middle of the ink layer above every pixel whose 3×3 neighbourhood agrees (so the
  // glyph edges' smoothing does not count), through the public trilinear sampler.
  Sampler sampler = phantom.volume.sampler(Interpolation::Trilinear);
  const double offset = params.thickness / 2.0 + params.inkThickness / 2.0;
  double inkSum = 0.0, blankSum = 0.0;
  int inkCount = 0, blankCount = 0, misread = 0;
  for (int y = 1; y + 1 < ink.height(); ++y) {
    for (int x = 1; x + 1 < ink.width(); ++x) {
      int inked = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) inked += ink.at(x + dx, y + dy) > 0 ? 1 : 0;
      }
      if (inked != 0 && inked != 9) continue;
      const Vec2d sh = inkSheetPoint(x, y);
      const Vec3d p = sheet.point(sh.x, sh.y) + sheet.normal(sh.x) * offset;
      const float v = sampler.sampleIndex(p);
      if (inked == 9) {
        inkSum += v;
        ++inkCount;
        misread += v < params.papyrusLevel * 0.5 + params.inkContrast * 0.5 ? 1 : 0;
      } else {
        blankSum += v;
        ++blankCount;
        misread += v > params.papyrusLevel * 0.5 ? 1 : 0;
      }
    }
  }
  ASSERT_GT(inkCount, 500);
  ASSERT_GT(blankCount, 5000);
  EXPECT_EQ(misread, 0);
  EXPECT_GT(inkSum / inkCount, 0.5 * params.papyrusLevel + 0.8 * params.inkContrast);
  EXPECT_LT(blankSum / blankCount, 0.1 * params.papyrusLevel);
}

TEST(PhantomVolume, RecordsItsExtentAndMetadataAndLeavesAirInactive) {
  const PhantomVolumeParams params = smallParams();
  const PhantomVolume phantom = makePhantomVolume(params);
  const VolumeInfo& info = phantom.volume.info();
  EXPECT_EQ(info.dims, phantom.dims);
  EXPECT_EQ(info.indexMin, phantom.indexMin);
  EXPECT_EQ(info.sourceDtype, "uint16");
  EXPECT_DOUBLE_EQ(info.voxelSizeUm, 7.91);
  EXPECT_NE(info.source.find("phantom"), std::string::npos);
  ASSERT_TRUE(info.stats);
  EXPECT_GE(info.stats->min, 1.0);  // air (0) is inactive
  EXPECT_LE(info.stats->max, 65535.0);
  EXPECT_LT(info.activeVoxels, std::uint64_t(info.dims[0]) * info.dims[1] * info.dims[2] / 3);
  EXPECT_EQ(phantom.volume.voxel(100, 100, 20), 0.0f);  // the axis of the roll is air
  EXPECT_FALSE(phantom.text.empty());
  EXPECT_GE(phantom.seconds, 0.0);
}

TEST(PhantomVolume, IsDeterministicAndSurvivesAVdbRoundTrip) {
  const PhantomVolumeParams params = smallParams();
  const PhantomVolume a = makePhantomVolume(params);
  const PhantomVolume b = makePhantomVolume(params);
  test::TempDir dir;
  writeVolume(dir / "phantom.vdb", a.volume);
  const Volume back = openVolume(dir / "phantom.vdb");
  EXPECT_EQ(back.info().activeVoxels, a.volume.info().activeVoxels);
  const auto& lo = a.indexMin;
  for (int z = lo[2]; z < lo[2] + a.dims[2]; z += 7) {
    for (int y = lo[1]; y < lo[1] + a.dims[1]; y += 3) {
      for (int x = lo[0]; x < lo[0] + a.dims[0]; ++x) {
        ASSERT_EQ(a.volume.voxel(x, y, z), b.volume.voxel(x, y, z));
        ASSERT_EQ(a.volume.voxel(x, y, z), back.voxel(x, y, z));
      }
    }
  }
}

}  // namespace
}  // namespace unfurl::phantom
