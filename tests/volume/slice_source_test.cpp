#include "slice_source.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "source_test_helpers.hpp"
#include "test_support.hpp"

namespace {

using namespace unfurl::test;

constexpr int kW = 12, kH = 7, kD = 3;

TEST(SliceSource, DispatchesOnThePathAndReadsTheSameVoxelsFromEveryFormat) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  const std::string little = bytesOf(volume, false);
  writeTiffFolder(dir / "folder", volume, kW, kH, kD, sliceName);
  writeTiff(dir / "stack.tif", volume.data(), kW, kH, {}, kD);
  writeTiff(dir / "STACK2.TIFF", volume.data(), kW, kH, {}, kD);
  const std::string nrrd = "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 12 7 3\nendian: little\nencoding: raw\n";
  writeFile(dir / "a.nrrd", nrrd + "\n" + little);
  writeFile(dir / "a.raw", little);
  writeFile(dir / "b.NHDR", nrrd + "data file: a.raw\n");
  const std::string mhd = "NDims = 3\nDimSize = 12 7 3\nElementType = MET_USHORT\nElementDataFile = ";
  writeFile(dir / "c.mhd", mhd + "a.raw\n");
  writeFile(dir / "d.mha", mhd + "LOCAL\n" + little);

  const std::pair<const char*, const char*> cases[] = {
      {"folder", "tiff-stack"},
      {"stack.tif", "tiff-multipage"},
      {"STACK2.TIFF", "tiff-multipage"},
      {"a.nrrd", "nrrd"},
      {"b.NHDR", "nrrd"},
      {"c.mhd", "metaimage"},
      {"d.mha", "metaimage"},
  };
  for (const auto& [name, format] : cases) {
    SCOPED_TRACE(name);
    const auto source = openSliceSource(dir / name);
    EXPECT_EQ(source->info().format, format);
    EXPECT_EQ(source->info().path, dir / name);
    EXPECT_EQ(source->info().dtype, "uint16");
    expectVoxelForVoxel(*source, volume);
  }
}

TEST(SliceSource, RejectsUnknownKindsNamingTheAcceptedOnes) {
  TempDir dir;
  writeFile(dir / "scan.raw", std::string(8, '\0'));
  expectError([&] { openSliceSource(dir / "scan.raw"); }, Status::InvalidInput,
              {"scan.raw", "'.raw'", "folder of TIFF slices", ".tif/.tiff", ".nrrd/.nhdr", ".mhd/.mha"});
  writeFile(dir / "noext", "x");
  expectError([&] { openSliceSource(dir / "noext"); }, Status::InvalidInput, {"noext", "no extension"});
  expectError([&] { openSliceSource(dir / "missing.nrrd"); }, Status::Io, {"missing.nrrd", "no such file"});
}

}  // namespace
