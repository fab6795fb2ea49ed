#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "slice_source.hpp"
#include "source_test_helpers.hpp"
#include "test_support.hpp"

namespace {

using namespace unfurl::test;

constexpr int kW = 64, kH = 64, kD = 32;

std::string mhd(const std::string& type, const std::string& sizes, const std::string& more, const std::string& file) {
  return "ObjectType = Image\nNDims = 3\nBinaryData = True\nDimSize = " + sizes + "\nElementType = " + type + "\n" +
         more + "ElementDataFile = " + file + "\n";
}

TEST(MetaImageSource, ReadsMhdWithARawFileVoxelForVoxel) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  writeFile(dir / "scan.raw", bytesOf(volume, false));
  writeFile(dir / "scan.mhd",
            mhd("MET_USHORT", "64 64 32",
                "BinaryDataByteOrderMSB = False\nCompressedData = False\nTransformMatrix = 1 0 0 0 1 0 0 0 1\n"
                "Offset = 0 0 0\nElementSpacing = 7.91 7.91 7.91\n",
                "scan.raw"));
  const auto source = openMetaImageSource(dir / "scan.mhd");
  expectCleanInfo(source->info(), "metaimage", "uint16", kW, kH, kD, 7.91);
  expectVoxelForVoxel(*source, volume);
}

TEST(MetaImageSource, ReadsMhaWithLocalData) {
  TempDir dir;
  const auto volume = makeVolume<float>(kW, kH, kD, patternF);
  writeFile(dir / "scan.mha",
            mhd("MET_FLOAT", "64 64 32", "ElementSpacing = 2 2 2\n", "LOCAL") + bytesOf(volume, false));
  const auto source = openMetaImageSource(dir / "scan.mha");
  EXPECT_EQ(source->info().dtype, "float32");
  expectVoxelForVoxel(*source, volume);
}

TEST(MetaImageSource, ReadsBigEndianDataUnderEitherKey) {
  TempDir dir;
  const auto volume = makeVolume<std::int16_t>(kW, kH, 4, patternS16);
  writeFile(dir / "a.mha",
            mhd("MET_SHORT", "64 64 4", "BinaryDataByteOrderMSB = True\n", "LOCAL") + bytesOf(volume, true));
  writeFile(dir / "b.mha",
            mhd("MET_SHORT", "64 64 4", "ElementByteOrderMSB = True\n", "LOCAL") + bytesOf(volume, true));
  expectVoxelForVoxel(*openMetaImageSource(dir / "a.mha"), volume);
  expectVoxelForVoxel(*openMetaImageSource(dir / "b.mha"), volume);
}

TEST(MetaImageSource, ReadsZlibCompressedData) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  const std::string z = zlibBytes(bytesOf(volume, false));
  writeFile(dir / "scan.zraw", z);
  writeFile(dir / "scan.mhd",
            mhd("MET_USHORT", "64 64 32",
                "CompressedData = True\nCompressedDataSize = " + std::to_string(z.size()) + "\n", "scan.zraw"));
  expectVoxelForVoxel(*openMetaImageSource(dir / "scan.mhd"), volume);
  // LOCAL, without CompressedDataSize.
  writeFile(dir / "scan.mha", mhd("MET_USHORT", "64 64 32", "CompressedData = True\n", "LOCAL") + z);
  expectVoxelForVoxel(*openMetaImageSource(dir / "scan.mha"), volume);
}

TEST(MetaImageSource, SkipsHeaderSizeBytesOrReadsTheEndOfTheFile) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(16, 8, 4, pattern8);
  writeFile(dir / "a.raw", std::string(256, 'h') + bytesOf(volume, false));
  writeFile(dir / "a.mhd", mhd("MET_UCHAR", "16 8 4", "HeaderSize = 256\n", "a.raw"));
  expectVoxelForVoxel(*openMetaImageSource(dir / "a.mhd"), volume);
  writeFile(dir / "b.mhd", mhd("MET_UCHAR", "16 8 4", "HeaderSize = -1\n", "a.raw"));
  expectVoxelForVoxel(*openMetaImageSource(dir / "b.mhd"), volume);
}

TEST(MetaImageSource, ReadsAsciiData) {
  TempDir dir;
  const auto volume = makeVolume<std::int16_t>(4, 3, 2, patternS16);
  std::string text;
  for (const std::int16_t v : volume) text += std::to_string(v) + "\n";
  writeFile(dir / "a.mha",
            "NDims = 3\nDimSize = 4 3 2\nElementType = MET_SHORT\nBinaryData = False\n"
            "ElementDataFile = LOCAL\n" +
                text);
  expectVoxelForVoxel(*openMetaImageSource(dir / "a.mha"), volume);
}

TEST(MetaImageSource, WarnsThatDoublesAnd32BitIntegersLosePrecision) {
  TempDir dir;
  // Writes the 4 × 4 × 2 `volume` of MetaImage type `met` to `name`, which must read as `dtype` with
  // one warning saying `warning`, voxel for voxel.
  const auto expectOneWarning = [&](const std::string& name, const auto& volume, const std::string& met,
                                    const std::string& dtype, const std::string& warning) {
    SCOPED_TRACE(name);
    writeFile(dir / name, mhd(met, "4 4 2", "", "LOCAL") + bytesOf(volume, false));
    const auto source = openMetaImageSource(dir / name);
    EXPECT_EQ(source->info().dtype, dtype);
    ASSERT_EQ(source->info().warnings.size(), 1u);
    EXPECT_TRUE(contains(source->info().warnings[0], warning)) << source->info().warnings[0];
    expectVoxelForVoxel(*source, volume);
  };
  expectOneWarning("d.mha", makeVolume<double>(4, 4, 2, [](int x, int y, int z) { return 0.5 * x - y + 1e6 * z; }),
                   "MET_DOUBLE", "float64", "float64");
  expectOneWarning("i.mha", makeVolume<std::int32_t>(4, 4, 2, [](int x, int y, int z) { return -70000 * x + y + z; }),
                   "MET_INT", "int32", "2^24");
}

// --- malformed files ---------------------------------------------------------------------------------

TEST(MetaImageSource, RejectsTruncatedRawDataUpFront) {
  TempDir dir;
  writeFile(dir / "scan.raw", std::string(1000, 'x'));
  writeFile(dir / "scan.mhd", mhd("MET_USHORT", "64 64 32", "", "scan.raw"));
  expectError([&] { openMetaImageSource(dir / "scan.mhd"); }, Status::Io,
              {(dir / "scan.raw").string(), "scan.mhd",
               "truncated: header says 64 x 64 x 32 uint16 (262144 bytes) but the data holds 1000 bytes"});
  writeFile(dir / "scan.mha", mhd("MET_USHORT", "64 64 32", "", "LOCAL") + std::string(1000, 'x'));
  expectError([&] { openMetaImageSource(dir / "scan.mha"); }, Status::Io,
              {(dir / "scan.mha").string(), "truncated", "1000 bytes"});
  writeFile(dir / "tail.mhd", mhd("MET_USHORT", "64 64 32", "HeaderSize = -1\n", "scan.raw"));
  expectError([&] { openMetaImageSource(dir / "tail.mhd"); }, Status::Io,
              {"scan.raw", "truncated", "the file holds 1000 bytes"});
}

TEST(MetaImageSource, ReportsTruncatedCompressedData) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  std::string z = zlibBytes(bytesOf(volume, false));
  z.resize(z.size() / 3);
  writeFile(dir / "scan.mha", mhd("MET_USHORT", "64 64 32", "CompressedData = True\n", "LOCAL") + z);
  const std::string message = errorReadingEverySlice(*openMetaImageSource(dir / "scan.mha"), Status::Io);
  EXPECT_TRUE(contains(message, "scan.mha")) << message;
  EXPECT_TRUE(contains(message, "truncated zlib stream")) << message;
  // CompressedDataSize larger than the file.
  writeFile(dir / "big.mha",
            mhd("MET_USHORT", "64 64 32", "CompressedData = True\nCompressedDataSize = 999999\n", "LOCAL") + z);
  expectError([&] { openMetaImageSource(dir / "big.mha"); }, Status::Io, {"big.mha", "truncated", "999999"});
}

TEST(MetaImageSource, RejectsAbsurdSizesBeforeReadingAnything) {
  TempDir dir;
  const auto start = std::chrono::steady_clock::now();
  writeFile(dir / "a.mha", mhd("MET_USHORT", "1000000 1000000 1000000", "", "LOCAL") + "xx");
  expectError([&] { openMetaImageSource(dir / "a.mha"); }, Status::InvalidInput,
              {"a.mha", "1000000 x 1000000 x 1000000", "2^40"});
  writeFile(dir / "b.mha", mhd("MET_UCHAR", "10000 10000 10000", "", "LOCAL") + "xx");
  expectError([&] { openMetaImageSource(dir / "b.mha"); }, Status::Io, {"b.mha", "truncated", "1000000000000 bytes"});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 2.0);
}

TEST(MetaImageSource, RejectsAMissingDataFile) {
  TempDir dir;
  writeFile(dir / "scan.mhd", mhd("MET_UCHAR", "2 2 2", "", "scan.raw"));
  expectError([&] { openMetaImageSource(dir / "scan.mhd"); }, Status::Io,
              {(dir / "scan.raw").string(), "no such file", "scan.mhd"});
  expectError([&] { openMetaImageSource(dir / "absent.mhd"); }, Status::Io, {"absent.mhd", "no such file"});
}

TEST(MetaImageSource, RejectsMalformedHeaders) {
  TempDir dir;
  const auto check = [&](const std::string& text, std::initializer_list<std::string> parts) {
    writeFile(dir / "m.mha", text);
    expectError([&] { openMetaImageSource(dir / "m.mha"); }, Status::InvalidInput, parts);
  };
  check(mhd("MET_UCHAR_ARRAY", "2 2 2", "", "LOCAL"), {"m.mha", "line 5", "unsupported element type"});
  check(mhd("MET_LONG", "2 2 2", "", "LOCAL"), {"MET_LONG", "MET_USHORT"});
  check(mhd("MET_UCHAR", "2 2 2", "ElementNumberOfChannels = 3\n", "LOCAL"), {"line 6", "need 1 (greyscale)"});
  check("NDims = 2\nDimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n", {"line 1", "need 3"});
  check(mhd("MET_UCHAR", "2 2", "", "LOCAL"), {"line 4", "DimSize", "2 values, expected 3"});
  check(mhd("MET_UCHAR", "2 2 2", "BinaryDataByteOrderMSB = Maybe\n", "LOCAL"), {"line 6", "not True or False"});
  check(mhd("MET_UCHAR", "2 2 2", "CompressedData = True\nHeaderSize = -1\n", "LOCAL"), {"line 7", "-1"});
  check(mhd("MET_UCHAR", "2 2 2", "", "LIST"), {"several files"});
  check(mhd("MET_UCHAR", "2 2 2", "", "slice%03d.raw 1 2 1"), {"several files"});
  check("ObjectType = Mesh\nNDims = 3\nElementDataFile = LOCAL\n", {"line 1", "expected Image"});
  check("NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n", {"no ElementDataFile"});
  check("NDims = 3\nDimSize = 2 2 2\nElementDataFile = LOCAL\n", {"no ElementType"});
  check("\x89PNG garbage\n", {"line 1", "Key = Value"});
  check(mhd("MET_UCHAR", "2 2 2", "NDims = 3\n", "LOCAL"), {"line 6", "given twice"});
  // A NUL would cut the data file's name (and messages) short.
  std::string nul = "scan.raw?.txt";
  nul[nul.find('?')] = '\0';
  check(mhd("MET_UCHAR", "2 2 2", "", nul), {"m.mha", "NUL byte in a header line"});
}

}  // namespace
