#include "raw_reader.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "source_test_helpers.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using unfurl::Status;
using namespace unfurl::volume::detail;
using namespace unfurl::test;

std::vector<float> convert(const std::string& bytes, SampleType type, bool bigEndian) {
  std::vector<float> out(bytes.size() / sampleBytes(type));
  convertSamples(bytes.data(), out.size(), type, bigEndian, out.data());
  return out;
}

TEST(RawReader, ConvertsEveryTypeFromKnownBytesInBothByteOrders) {
  using V = std::vector<float>;
  EXPECT_EQ(convert("\x80\x7f\xff", SampleType::Int8, false), (V{-128, 127, -1}));
  EXPECT_EQ(convert("\x80\x7f\xff", SampleType::UInt8, true), (V{128, 127, 255}));
  EXPECT_EQ(convert(std::string("\x00\x80\xff\xff", 4), SampleType::Int16, false), (V{-32768, -1}));
  EXPECT_EQ(convert(std::string("\x80\x00\xff\xfe", 4), SampleType::Int16, true), (V{-32768, -2}));
  EXPECT_EQ(convert(std::string("\xfe\xff\x01\x00", 4), SampleType::UInt16, false), (V{65534, 1}));
  EXPECT_EQ(convert(std::string("\xfe\xff\x01\x00", 4), SampleType::UInt16, true), (V{65279, 256}));
  EXPECT_EQ(convert(std::string("\xff\xff\xff\xff\x00\x00\x01\x00", 8), SampleType::Int32, false), (V{-1, 65536}));
  EXPECT_EQ(convert(std::string("\x00\x00\x01\x00", 4), SampleType::UInt32, true), (V{256}));
  EXPECT_EQ(convert(std::string("\x3f\xc0\x00\x00", 4), SampleType::Float32, true), (V{1.5f}));
  EXPECT_EQ(convert(std::string("\x00\x00\xc0\x3f", 4), SampleType::Float32, false), (V{1.5f}));
  EXPECT_EQ(convert(std::string("\xc0\x04\x00\x00\x00\x00\x00\x00", 8), SampleType::Float64, true), (V{-2.5f}));
  EXPECT_EQ(convert(std::string("\x00\x00\x00\x00\x00\x00\x04\xc0", 8), SampleType::Float64, false), (V{-2.5f}));
}

TEST(RawReader, ConvertsEvery16BitValueExactly) {
  std::vector<std::uint16_t> all(65536);
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = std::uint16_t(i);
  for (const bool big : {false, true}) {
    const std::string bytes = bytesOf(all, big);
    const std::vector<float> u = convert(bytes, SampleType::UInt16, big);
    const std::vector<float> s = convert(bytes, SampleType::Int16, big);
    for (std::size_t i = 0; i < all.size(); ++i) {
      ASSERT_EQ(u[i], float(i)) << i;
      ASSERT_EQ(s[i], float(std::int16_t(std::uint16_t(i)))) << i;
    }
  }
}

TEST(RawReader, NamesTypesAndWarnsOnlyForLossyOnes) {
  for (const SampleType t :
       {SampleType::Int8, SampleType::UInt8, SampleType::Int16, SampleType::UInt16, SampleType::Float32}) {
    unfurl::volume::detail::SliceSourceInfo info;
    setSampleType(info, t);
    EXPECT_TRUE(info.warnings.empty()) << sampleTypeName(t);
    EXPECT_FALSE(losesPrecisionAsFloat(t));
  }
  for (const SampleType t : {SampleType::Int32, SampleType::UInt32, SampleType::Float64}) {
    unfurl::volume::detail::SliceSourceInfo info;
    info.path = "scan.nrrd";
    setSampleType(info, t);
    EXPECT_EQ(info.dtype, sampleTypeName(t));
    ASSERT_EQ(info.warnings.size(), 1u);
    EXPECT_TRUE(contains(info.warnings[0], "scan.nrrd")) << info.warnings[0];
    EXPECT_TRUE(contains(info.warnings[0], sampleTypeName(t))) << info.warnings[0];
  }
  EXPECT_STREQ(sampleTypeName(SampleType::UInt16), "uint16");
  EXPECT_EQ(sampleBytes(SampleType::Float64), 8u);
}

TEST(RawReader, ChecksVolumeSizesBeforeAnyAllocation) {
  const fs::path p = "h.nrrd";
  EXPECT_NO_THROW(checkVolumeSize(p, 1 << 14, 1 << 14, 1 << 12));  // exactly 2^40 voxels
  expectError([&] { checkVolumeSize(p, 1 << 14, 1 << 14, (1 << 12) + 1); }, Status::InvalidInput,
              {"h.nrrd", "16384 x 16384 x 4097", "2^40"});
  expectError([&] { checkVolumeSize(p, 0, 5, 5); }, Status::InvalidInput, {"at least 1"});
  expectError([&] { checkVolumeSize(p, std::uint64_t(1) << 31, 1, 1); }, Status::InvalidInput, {"exceeds"});
  expectError([&] { checkVolumeSize(p, 2000000000, 2000000000, 2000000000); }, Status::InvalidInput, {"overflows"});
  expectError([&] { checkVolumeSize(p, 70000, 70000, 1); }, Status::InvalidInput, {"per slice"});
}

RawLayout layoutOf(const fs::path& path, DataEncoding encoding, int w, int h, int d) {
  RawLayout l;
  l.dataPath = path;
  l.headerPath = path.string() + ".hdr";
  l.encoding = encoding;
  l.type = SampleType::UInt16;
  l.bigEndian = true;
  l.width = w;
  l.height = h;
  l.depth = d;
  l.chunkBytes = 6;  // three samples: every slice spans several chunks
  return l;
}

std::string asciiOf(const std::vector<std::uint16_t>& v) {
  std::string text;
  for (std::size_t i = 0; i < v.size(); ++i) text += std::to_string(v[i]) + (i % 3 == 0 ? ",\n" : "  \t");
  return text;
}

TEST(RawReader, StreamsSlicesThroughChunksSmallerThanASliceInEveryEncoding) {
  TempDir dir;
  constexpr int w = 7, h = 5, d = 4;
  const auto volume = makeVolume<std::uint16_t>(w, h, d, pattern16);
  writeFile(dir / "raw", "pre" + bytesOf(volume, true));
  writeFile(dir / "gz", gzipBytes(bytesOf(volume, true)));
  writeFile(dir / "txt", asciiOf(volume));
  for (const auto& [name, encoding] : {std::pair{"raw", DataEncoding::Raw}, std::pair{"gz", DataEncoding::Zlib},
                                       std::pair{"txt", DataEncoding::Ascii}}) {
    SCOPED_TRACE(name);
    RawLayout layout = layoutOf(dir / name, encoding, w, h, d);
    if (encoding == DataEncoding::Raw) layout.offset = 3;
    RawSliceReader reader(layout);
    std::vector<float> out(w * h);
    for (int z = 0; z < d; ++z) {
      reader.readSlice(z, out.data());
      for (int i = 0; i < w * h; ++i) ASSERT_EQ(out[std::size_t(i)], float(volume[std::size_t(z * w * h + i)])) << z;
    }
  }
}

TEST(RawReader, SkipsSlicesInEveryEncoding) {
  TempDir dir;
  constexpr int w = 6, h = 4, d = 5;
  const auto volume = makeVolume<std::uint16_t>(w, h, d, pattern16);
  writeFile(dir / "raw", bytesOf(volume, true));
  writeFile(dir / "gz", zlibBytes(bytesOf(volume, true)));
  writeFile(dir / "txt", asciiOf(volume));
  for (const auto& [name, encoding] : {std::pair{"raw", DataEncoding::Raw}, std::pair{"gz", DataEncoding::Zlib},
                                       std::pair{"txt", DataEncoding::Ascii}}) {
    SCOPED_TRACE(name);
    RawSliceReader reader(layoutOf(dir / name, encoding, w, h, d));
    std::vector<float> out(w * h);
    for (int z : {1, 4}) {
      reader.readSlice(z, out.data());
      for (int i = 0; i < w * h; ++i) ASSERT_EQ(out[std::size_t(i)], float(volume[std::size_t(z * w * h + i)])) << z;
    }
    expectError([&] { reader.readSlice(4, out.data()); }, Status::Internal, {"increasing z"});
  }
}

TEST(RawReader, ReadsConcatenatedGzipMembers) {
  TempDir dir;
  constexpr int w = 8, h = 8, d = 3;
  const auto volume = makeVolume<std::uint16_t>(w, h, d, pattern16);
  const std::string bytes = bytesOf(volume, true);
  writeFile(dir / "gz", gzipBytes(bytes.substr(0, 100)) + gzipBytes(bytes.substr(100)));
  RawSliceReader reader(layoutOf(dir / "gz", DataEncoding::Zlib, w, h, d));
  std::vector<float> out(w * h);
  for (int z = 0; z < d; ++z) {
    reader.readSlice(z, out.data());
    for (int i = 0; i < w * h; ++i) ASSERT_EQ(out[std::size_t(i)], float(volume[std::size_t(z * w * h + i)]));
  }
}

TEST(RawReader, StopsAtTheCompressedSizeAndReportsCorruptData) {
  TempDir dir;
  constexpr int w = 32, h = 32, d = 4;
  const auto volume = makeVolume<std::uint16_t>(w, h, d, pattern16);
  const std::string z = zlibBytes(bytesOf(volume, true));
  writeFile(dir / "z", z);
  RawLayout layout = layoutOf(dir / "z", DataEncoding::Zlib, w, h, d);
  layout.chunkBytes = 1 << 12;
  layout.compressedBytes = z.size() / 2;
  RawSliceReader limited(layout);
  std::vector<float> out(w * h);
  expectError(
      [&] {
        for (int k = 0; k < d; ++k) limited.readSlice(k, out.data());
      },
      Status::Io, {"truncated zlib stream", "z.hdr"});
  std::string bad = z;
  bad[0] = 'X';  // not a zlib or gzip header
  writeFile(dir / "bad", bad);
  RawSliceReader corrupt(layoutOf(dir / "bad", DataEncoding::Zlib, w, h, d));
  expectError([&] { corrupt.readSlice(0, out.data()); }, Status::Io, {"bad", "corrupt zlib data", "header"});
}

TEST(RawReader, SkipLinesFindsTheByteAfterTheLastNewline) {
  TempDir dir;
  writeFile(dir / "f", "ab\ncd\r\nef\nrest");
  EXPECT_EQ(skipLines(dir / "f", 0, 0), 0u);
  EXPECT_EQ(skipLines(dir / "f", 0, 1), 3u);
  EXPECT_EQ(skipLines(dir / "f", 0, 3), 10u);
  EXPECT_EQ(skipLines(dir / "f", 3, 1), 7u);
  expectError([&] { skipLines(dir / "f", 0, 4); }, Status::Io, {"line skip 4", "only 3 lines"});
}

TEST(RawReader, RejectsDataOffsetsPastTheEndOfTheFile) {
  TempDir dir;
  writeFile(dir / "raw", std::string(10, 'x'));
  RawLayout layout = layoutOf(dir / "raw", DataEncoding::Raw, 1, 1, 1);
  layout.offset = 11;
  expectError([&] { RawSliceReader reader(layout); }, Status::Io, {"byte 11", "past the end", "10 bytes"});
}

}  // namespace
