// .vdb round trips, grids written by OpenVDB itself (double, half, unnamed, non-scalar) and errors.

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <sys/resource.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <vector>

#include "test_support.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::volume {
namespace {

Volume smallVolume(const std::string& dtype, double voxelSize = 7.91) {
  BuildOptions options;
  options.voxelSizeUm = voxelSize;
  options.sourceDtype = dtype;
  options.source = "scan 42";
  options.threshold = 1.0f;
  options.indexMin = {-3, 4, 10};
  VolumeBuilder builder(24, 20, options);
  std::vector<float> slice(24 * 20);
  for (int z = 0; z < 17; ++z) {
    for (int i = 0; i < 24 * 20; ++i) slice[i] = float((i * 37 + z * 101) % (dtype == "uint8" ? 256 : 65536));
    builder.addSlice(z, slice.data());
  }
  return builder.finish();
}

void expectSameVoxels(const Volume& a, const Volume& b) {
  for (int z = 8; z < 30; ++z) {
    for (int y = 2; y < 26; ++y) {
      for (int x = -5; x < 23; ++x) ASSERT_EQ(a.voxel(x, y, z), b.voxel(x, y, z)) << x << " " << y << " " << z;
    }
  }
}

TEST(VolumeFile, RoundTripKeepsValuesVoxelSizeAndMetadata) {
  test::TempDir dir;
  const Volume original = smallVolume("uint16");
  writeVolume(dir / "v.vdb", original);
  for (bool delayed : {true, false}) {
    OpenOptions open;
    open.delayedLoad = delayed;
    const Volume back = openVolume(dir / "v.vdb", open);
    expectSameVoxels(original, back);
    const VolumeInfo& info = back.info();
    EXPECT_EQ(info.path, dir / "v.vdb");
    EXPECT_EQ(info.voxelSizeUm, 7.91);
    EXPECT_TRUE(info.voxelSizeFromMetadata);
    EXPECT_EQ(info.sourceDtype, "uint16");
    EXPECT_EQ(info.source, "scan 42");
    EXPECT_EQ(info.dims, original.info().dims);
    EXPECT_EQ(info.indexMin, original.info().indexMin);
    EXPECT_EQ(info.activeVoxels, original.info().activeVoxels);
    ASSERT_TRUE(info.stats);
    EXPECT_EQ(info.stats->percentiles, original.info().stats->percentiles);
    EXPECT_EQ(info.stats->max, original.info().stats->max);
    EXPECT_FALSE(info.storedAsHalf);
    EXPECT_TRUE(info.metadata.count("unfurl:version"));
    EXPECT_NEAR(back.indexToWorld({1, 2, 3}).y, 2 * 7.91, 1e-9);
    Sampler s = back.sampler(Interpolation::Tricubic);
    EXPECT_EQ(s.sampleIndex({3.3, 9.1, 15.7}), original.sampleIndex({3.3, 9.1, 15.7}, Interpolation::Tricubic));
  }
  // Nothing but the file itself is left in the folder.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

TEST(VolumeFile, HalfStorageIsExactFor8BitDataAndRefusedFor16Bit) {
  test::TempDir dir;
  WriteOptions half;
  half.saveAsHalf = true;
  test::expectError([&] { writeVolume(dir / "h.vdb", smallVolume("uint16"), half); }, Status::InvalidInput,
                    {"h.vdb", "half", "uint16"});
  EXPECT_FALSE(std::filesystem::exists(dir / "h.vdb"));
  const Volume bytes = smallVolume("uint8");
  writeVolume(dir / "h.vdb", bytes, half);
  const Volume back = openVolume(dir / "h.vdb");
  EXPECT_TRUE(back.info().storedAsHalf);
  expectSameVoxels(bytes, back);
  WriteOptions plain;
  plain.compress = false;
  writeVolume(dir / "plain.vdb", bytes, plain);
  expectSameVoxels(bytes, openVolume(dir / "plain.vdb"));
  EXPECT_GT(std::filesystem::file_size(dir / "plain.vdb"), std::filesystem::file_size(dir / "h.vdb"));
}

TEST(VolumeFile, ReadsGridsWrittenByOpenVdbItself) {
  test::TempDir dir;
  openvdb::initialize();
  auto vec = openvdb::Vec3SGrid::create();
  vec->setName("velocity");
  auto dbl = openvdb::DoubleGrid::create(-1.0);
  dbl->setName("density");
  dbl->setTransform(openvdb::math::Transform::createLinearTransform(0.5));
  auto acc = dbl->getAccessor();
  for (int i = 0; i < 10; ++i) acc.setValue(openvdb::Coord(i, 2 * i, 3), 0.25 * i);
  auto flt = openvdb::FloatGrid::create(0.0f);
  flt->setName("other");
  flt->getAccessor().setValue(openvdb::Coord(1, 1, 1), 3.0f);
  flt->setSaveFloatAsHalf(true);
  openvdb::io::File((dir / "foreign.vdb").string()).write({vec, dbl, flt});

  // The first scalar grid (skipping the vector grid), with its transform as the voxel size.
  const Volume first = openVolume(dir / "foreign.vdb");
  EXPECT_EQ(first.info().gridName, "density");
  EXPECT_EQ(first.info().valueType, "double");
  EXPECT_EQ(first.info().sourceDtype, "float64");
  EXPECT_EQ(first.info().voxelSizeUm, 0.5);
  EXPECT_FALSE(first.info().voxelSizeFromMetadata);
  EXPECT_EQ(first.info().background, -1.0f);
  EXPECT_EQ(first.info().activeVoxels, 10u);
  EXPECT_EQ(first.info().dims, (std::array<int, 3>{10, 19, 1}));
  EXPECT_FALSE(first.info().stats);
  EXPECT_EQ(first.voxel(4, 8, 3), 1.0f);
  EXPECT_EQ(first.voxel(4, 9, 3), -1.0f);                                         // background
  EXPECT_FLOAT_EQ(first.sampleWorld({2.25, 4.0, 1.5}), 0.5f * (1.0f + (-1.0f)));  // x = 4.5 between 4 and 5

  OpenOptions byName;
  byName.gridName = "other";
  const Volume other = openVolume(dir / "foreign.vdb", byName);
  EXPECT_TRUE(other.info().storedAsHalf);
  EXPECT_EQ(other.voxel(1, 1, 1), 3.0f);

  byName.gridName = "velocity";
  test::expectError([&] { openVolume(dir / "foreign.vdb", byName); }, Status::InvalidInput,
                    {"foreign.vdb", "velocity", "vec3s"});
  byName.gridName = "missing";
  test::expectError([&] { openVolume(dir / "foreign.vdb", byName); }, Status::InvalidInput,
                    {"foreign.vdb", "no grid named 'missing'", "'density'", "'other'"});
  openvdb::io::File((dir / "vectors.vdb").string()).write({vec});
  test::expectError([&] { openVolume(dir / "vectors.vdb"); }, Status::InvalidInput,
                    {"vectors.vdb", "no float or double grid"});
}

TEST(VolumeFile, RefusesARecordedExtentThatIsNotABoxOfVoxels) {
  test::TempDir dir;
  openvdb::initialize();
  const auto write = [&](const openvdb::Vec3i& indexMin, const openvdb::Vec3i& dims) {
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setName("intensity");
    grid->getAccessor().setValue(openvdb::Coord(1, 1, 1), 5.0f);
    grid->insertMeta("unfurl:index_min", openvdb::Vec3IMetadata(indexMin));
    grid->insertMeta("unfurl:dims", openvdb::Vec3IMetadata(dims));
    openvdb::io::File((dir / "v.vdb").string()).write({grid});
  };
  write({0, 0, 0}, {4, 3, 2});
  EXPECT_EQ(openVolume(dir / "v.vdb").info().dims, (std::array<int, 3>{4, 3, 2}));
  write({0, 0, 0}, {0, 3, 2});
  test::expectError([&] { openVolume(dir / "v.vdb"); }, Status::InvalidInput,
                    {"v.vdb", "grid 'intensity'", "unfurl:dims", "0 x 3 x 2", "not a box of voxels"});
  write({2147483647, 0, 0}, {2, 1, 1});
  test::expectError([&] { openVolume(dir / "v.vdb"); }, Status::InvalidInput,
                    {"v.vdb", "(2147483647, 0, 0)", "within 32-bit coordinates"});
}

TEST(VolumeFile, RefusesASingularOrNonFiniteTransform) {
  // OpenVDB will not build such a transform, but reads one from a file: patch the scale of a
  // UniformScaleMap (its first Vec3d) to 0 or NaN along x.
  test::TempDir dir;
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("intensity");
  grid->getAccessor().setValue(openvdb::Coord(1, 1, 1), 5.0f);
  grid->setTransform(openvdb::math::Transform::createLinearTransform(2.0));
  openvdb::io::File((dir / "ok.vdb").string()).write({grid});
  EXPECT_EQ(openVolume(dir / "ok.vdb").info().voxelSizeUm, 2.0);
  const std::string bytes = test::readFile(dir / "ok.vdb");
  const std::size_t scale = bytes.find("UniformScaleMap") + std::string("UniformScaleMap").size();
  ASSERT_LT(scale, bytes.size());
  for (const double x : {0.0, std::nan("")}) {
    std::string patched = bytes;
    std::memcpy(patched.data() + scale, &x, sizeof x);
    test::writeFile(dir / "v.vdb", patched);
    test::expectError([&] { openVolume(dir / "v.vdb"); }, Status::InvalidInput,
                      {"v.vdb", "grid 'intensity'", "no usable size or position"});
  }
}

TEST(VolumeFile, ReportsUnreadableAndUnwritablePaths) {
  test::TempDir dir;
  test::expectError([&] { openVolume(dir / "none.vdb"); }, Status::Io, {"none.vdb", "no such file"});
  test::writeFile(dir / "text.vdb", "this is not a VDB file at all, just some text\n");
  test::expectError([&] { openVolume(dir / "text.vdb"); }, Status::InvalidInput, {"text.vdb", "not an OpenVDB file"});
  test::expectError([&] { openVolume(dir.path()); }, Status::Io, {"not a regular file"});
  test::expectError([&] { writeVolume(dir / "missing" / "v.vdb", smallVolume("uint16")); }, Status::Io,
                    {"v.vdb", "output folder does not exist"});
}

// A full disk (this process may write only 4 KiB per file for the moment; SIGXFSZ ignored so the
// write fails with EFBIG): an I/O error naming the file, and no truncated .vdb left behind.
// (OpenVDB's own io::File::write ignores such errors.)
TEST(VolumeFile, AFullDiskIsAnIoErrorAndLeavesNoTruncatedFile) {
  test::TempDir dir;
  const Volume v = smallVolume("uint16");
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto oldHandler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit tiny = saved;
  tiny.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &tiny), 0);
  std::string message;
  try {
    writeVolume(dir / "full.vdb", v);
  } catch (const Error& e) {
    message = e.what();
    EXPECT_EQ(e.status(), Status::Io) << message;
  }
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, oldHandler);
  EXPECT_NE(message.find("full.vdb"), std::string::npos) << message;
  EXPECT_NE(message.find("write failed"), std::string::npos) << message;
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 0);
  writeVolume(dir / "fits.vdb", v);  // and with the limit lifted it is written and reads back
  expectSameVoxels(openVolume(dir / "fits.vdb"), v);
}

}  // namespace
}  // namespace unfurl::volume
