#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "slice_source.hpp"
#include "source_test_helpers.hpp"
#include "test_support.hpp"

namespace {

using namespace unfurl::test;

constexpr int kW = 64, kH = 64, kD = 32;

std::string header(const std::string& type, const std::string& sizes, const std::string& more) {
  return "NRRD0004\n# Complete NRRD file format specification at:\n# http://teem.sourceforge.net/nrrd/format.html\n"
         "type: " +
         type + "\ndimension: 3\nsizes: " + sizes + "\n" + more;
}

/// Writes `data` to `dataFile` and the header `nhdr` to scan.nhdr beside it, in a fresh folder, and
/// expects scan.nhdr to read as `volume`, voxel for voxel.
template <typename T>
void expectDetachedReads(const std::vector<T>& volume, const std::string& dataFile, const std::string& data,
                         const std::string& nhdr) {
  TempDir dir;
  writeFile(dir / dataFile, data);
  writeFile(dir / "scan.nhdr", nhdr);
  expectVoxelForVoxel(*openNrrdSource(dir / "scan.nhdr"), volume);
}

TEST(NrrdSource, ReadsRawAttachedLittleEndianVoxelForVoxel) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  writeFile(dir / "v.nrrd", header("unsigned short", "64 64 32",
                                   "endian: little\nencoding: raw\nspacings: 7.91 7.91 7.91\ncontent: scroll:=1\n"
                                   "spacing:=not a field\n\n") +
                                bytesOf(volume, false));
  const auto source = openNrrdSource(dir / "v.nrrd");
  expectCleanInfo(source->info(), "nrrd", "uint16", kW, kH, kD, 7.91);
  expectVoxelForVoxel(*source, volume);
}

TEST(NrrdSource, ReadsGzipAttachedBigEndianVoxelForVoxel) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  writeFile(dir / "v.nrrd",
            header("uint16", "64 64 32", "endian: big\nencoding: gzip\n\n") + gzipBytes(bytesOf(volume, true)));
  const auto source = openNrrdSource(dir / "v.nrrd");
  EXPECT_FALSE(source->info().voxelSizeUm.has_value());
  expectVoxelForVoxel(*source, volume);
}

TEST(NrrdSource, ReadsGzipSlicesWithGaps) {
  TempDir dir;
  const auto volume = makeVolume<float>(kW, kH, kD, patternF);
  writeFile(dir / "v.nrrd",
            header("float", "64 64 32", "endian: little\nencoding: gz\n\n") + gzipBytes(bytesOf(volume, false)));
  const auto source = openNrrdSource(dir / "v.nrrd");
  std::vector<float> out(std::size_t(kW) * kH);
  for (int z : {3, 4, 20, 31}) {
    source->readSlice(z, out.data());
    for (std::size_t i = 0; i < out.size(); ++i) ASSERT_EQ(out[i], volume[std::size_t(z) * out.size() + i]) << z;
  }
}

TEST(NrrdSource, ReadsDetachedHeaderWithRawData) {
  TempDir dir;
  const auto volume = makeVolume<std::int16_t>(kW, kH, kD, patternS16);
  fs::create_directories(dir / "data");
  writeFile(dir / "data" / "scan.raw", bytesOf(volume, false));
  writeFile(dir / "scan.nhdr",
            header("short", "64 64 32",
                   "endian: little\nencoding: raw\nspace: right-anterior-superior\n"
                   "space directions: (0.0079,0,0) (0,0.0079,0) (0,0,0.0079)\nspace units: \"mm\" \"mm\" \"mm\"\n"
                   "data file: data/scan.raw\n"));
  const auto source = openNrrdSource(dir / "scan.nhdr");
  EXPECT_EQ(source->info().dtype, "int16");
  ASSERT_TRUE(source->info().voxelSizeUm.has_value());
  EXPECT_NEAR(*source->info().voxelSizeUm, 7.9, 1e-9);  // mm → µm
  expectVoxelForVoxel(*source, volume);
}

TEST(NrrdSource, ReadsDetachedHeaderWithGzipDataAndByteSkip) {
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  // Byte skip with gzip skips decoded bytes: 100 bytes of junk before the samples.
  expectDetachedReads(
      volume, "scan.raw.gz", gzipBytes(std::string(100, 'j') + bytesOf(volume, true)),
      header("ushort", "64 64 32", "endian: big\nencoding: gzip\nbyte skip: 100\ndatafile: scan.raw.gz\n"));
}

TEST(NrrdSource, AppliesLineSkipThenByteSkipToRawData) {
  const auto volume = makeVolume<std::uint8_t>(16, 8, 4, pattern8);
  expectDetachedReads(volume, "scan.raw",
                      "first line\nsecond line\n" + std::string(17, '\xee') + bytesOf(volume, false) + "tail",
                      header("uchar", "16 8 4", "encoding: raw\nline skip: 2\nbyte skip: 17\ndata file: scan.raw\n"));
}

TEST(NrrdSource, ByteSkipMinusOneReadsTheLastBytesOfTheFile) {
  const auto volume = makeVolume<std::uint16_t>(16, 8, 4, pattern16);
  expectDetachedReads(
      volume, "scan.raw", std::string(333, 'h') + bytesOf(volume, false),
      header("uint16_t", "16 8 4", "endian: little\nencoding: raw\nbyte skip: -1\ndata file: scan.raw\n"));
}

TEST(NrrdSource, ReadsAsciiEncoding) {
  TempDir dir;
  const auto volume = makeVolume<std::int16_t>(5, 4, 3, patternS16);
  std::string text;
  for (std::size_t i = 0; i < volume.size(); ++i) text += std::to_string(volume[i]) + (i % 5 == 4 ? "\n" : " ");
  writeFile(dir / "v.nrrd", header("int16", "5 4 3", "encoding: ascii\n\n") + text);
  expectVoxelForVoxel(*openNrrdSource(dir / "v.nrrd"), volume);
}

TEST(NrrdSource, AcceptsEveryNrrdSpellingOfTheSupportedTypes) {
  TempDir dir;
  struct Case {
    const char* spelling;
    const char* dtype;
  };
  const Case cases[] = {
      {"signed char", "int8"},
      {"int8", "int8"},
      {"int8_t", "int8"},
      {"uchar", "uint8"},
      {"unsigned char", "uint8"},
      {"uint8", "uint8"},
      {"uint8_t", "uint8"},
      {"short", "int16"},
      {"short int", "int16"},
      {"signed short", "int16"},
      {"signed short int", "int16"},
      {"int16", "int16"},
      {"int16_t", "int16"},
      {"ushort", "uint16"},
      {"unsigned short", "uint16"},
      {"unsigned short int", "uint16"},
      {"uint16", "uint16"},
      {"uint16_t", "uint16"},
      {"int", "int32"},
      {"signed int", "int32"},
      {"int32", "int32"},
      {"int32_t", "int32"},
      {"uint", "uint32"},
      {"unsigned int", "uint32"},
      {"uint32", "uint32"},
      {"uint32_t", "uint32"},
      {"float", "float32"},
      {"double", "float64"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.spelling);
    const std::string dtype = c.dtype;
    const auto value = [](int x, int y, int z) { return x + 3 * y + 6 * z - 5; };  // fits every type
    std::string data;
    std::vector<float> expected;
    const auto fill = [&](auto sample) {
      using T = decltype(sample);
      const auto v = makeVolume<T>(3, 2, 2, [&](int x, int y, int z) {
        const int raw = value(x, y, z);
        return std::is_signed_v<T> ? raw : raw + 5;
      });
      data = bytesOf(v, true);
      expected.assign(v.begin(), v.end());
    };
    if (dtype == "int8") fill(std::int8_t{});
    if (dtype == "uint8") fill(std::uint8_t{});
    if (dtype == "int16") fill(std::int16_t{});
    if (dtype == "uint16") fill(std::uint16_t{});
    if (dtype == "int32") fill(std::int32_t{});
    if (dtype == "uint32") fill(std::uint32_t{});
    if (dtype == "float32") fill(float{});
    if (dtype == "float64") fill(double{});
    writeFile(dir / "t.nrrd", header(c.spelling, "3 2 2", "endian: big\nencoding: raw\n\n") + data);
    const auto source = openNrrdSource(dir / "t.nrrd");
    EXPECT_EQ(source->info().dtype, dtype);
    const bool lossy = dtype == "int32" || dtype == "uint32" || dtype == "float64";
    EXPECT_EQ(source->info().warnings.size(), lossy ? 1u : 0u);
    if (lossy && !source->info().warnings.empty()) {
      EXPECT_TRUE(contains(source->info().warnings[0], "precision")) << source->info().warnings[0];
    }
    expectVoxelForVoxel(*source, expected);
  }
}

TEST(NrrdSource, AcceptsFourDimensionsWithALeadingAxisOfSizeOne) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(6, 5, 4, pattern8);
  writeFile(dir / "v.nrrd",
            "NRRD0005\ntype: uint8\ndimension: 4\nsizes: 1 6 5 4\nencoding: raw\nspace dimension: 3\n"
            "space directions: none (2,0,0) (0,2,0) (0,0,2)\n\n" +
                bytesOf(volume, false));
  const auto source = openNrrdSource(dir / "v.nrrd");
  EXPECT_EQ(source->info().width, 6);
  EXPECT_EQ(source->info().depth, 4);
  ASSERT_TRUE(source->info().voxelSizeUm.has_value());
  EXPECT_DOUBLE_EQ(*source->info().voxelSizeUm, 2.0);
  expectVoxelForVoxel(*source, volume);
  writeFile(dir / "v.nrrd",
            "NRRD0005\ntype: uint8\ndimension: 4\nsizes: 3 6 5 4\nencoding: raw\n\n" + std::string(360, '\0'));
  expectError([&] { openNrrdSource(dir / "v.nrrd"); }, Status::InvalidInput,
              {"v.nrrd", "line 4", "leading axis of size 1"});
}

TEST(NrrdSource, ConvertsSpacingsToMicronsByTheirUnits) {
  TempDir dir;
  const std::pair<const char*, double> cases[] = {
      {"units: \"mm\" \"mm\" \"mm\"\n", 4000.0},
      {"space units: \"um\" \"um\" \"um\"\n", 4.0},
      {"space units: \"cm\" \"cm\" \"cm\"\n", 40000.0},
      {"space units: mm mm mm\n", 4000.0},
      {"", 4.0},
  };
  for (const auto& [units, microns] : cases) {
    SCOPED_TRACE(units);
    writeFile(dir / "v.nrrd", header("uchar", "2 2 2", std::string("encoding: raw\nspacings: 4 4 4\n") + units + "\n") +
                                  std::string(8, 'a'));
    const auto source = openNrrdSource(dir / "v.nrrd");
    ASSERT_TRUE(source->info().voxelSizeUm.has_value());
    EXPECT_DOUBLE_EQ(*source->info().voxelSizeUm, microns);
    EXPECT_TRUE(source->info().warnings.empty());
  }
  writeFile(dir / "v.nrrd",
            header("uchar", "2 2 2", "encoding: raw\nspacings: 4 4 4\nunits: \"furlong\" \"furlong\" \"furlong\"\n\n") +
                std::string(8, 'a'));
  const auto source = openNrrdSource(dir / "v.nrrd");
  ASSERT_EQ(source->info().warnings.size(), 1u);
  EXPECT_TRUE(contains(source->info().warnings[0], "furlong")) << source->info().warnings[0];
  EXPECT_DOUBLE_EQ(*source->info().voxelSizeUm, 4.0);
}

TEST(NrrdSource, WarnsAboutAnisotropicVoxelsAndUsesX) {
  TempDir dir;
  writeFile(dir / "v.nrrd", header("uchar", "2 2 2", "encoding: raw\nspacings: 4 4 8\n\n") + std::string(8, '\1'));
  const auto source = openNrrdSource(dir / "v.nrrd");
  ASSERT_TRUE(source->info().voxelSizeUm.has_value());
  EXPECT_DOUBLE_EQ(*source->info().voxelSizeUm, 4.0);
  ASSERT_EQ(source->info().warnings.size(), 1u);
  EXPECT_TRUE(contains(source->info().warnings[0], "anisotropic")) << source->info().warnings[0];
}

// --- malformed files ---------------------------------------------------------------------------------

TEST(NrrdSource, RejectsTruncatedRawDataUpFront) {
  TempDir dir;
  writeFile(dir / "v.nrrd", header("ushort", "64 64 32", "endian: little\nencoding: raw\n\n") + std::string(1000, 'x'));
  expectError([&] { openNrrdSource(dir / "v.nrrd"); }, Status::Io,
              {(dir / "v.nrrd").string(),
               "truncated: header says 64 x 64 x 32 uint16 (262144 bytes) but the data holds 1000 bytes"});
  // The same for a detached data file: the message names the data file and its header.
  writeFile(dir / "d.raw", std::string(1000, 'x'));
  writeFile(dir / "d.nhdr", header("ushort", "64 64 32", "endian: little\nencoding: raw\ndata file: d.raw\n"));
  expectError([&] { openNrrdSource(dir / "d.nhdr"); }, Status::Io,
              {(dir / "d.raw").string(), "truncated", "262144 bytes", "1000 bytes", "d.nhdr"});
}

TEST(NrrdSource, ReportsATruncatedGzipStreamWhenItEnds) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  std::string gz = gzipBytes(bytesOf(volume, false));
  gz.resize(gz.size() / 2);
  writeFile(dir / "v.nrrd", header("ushort", "64 64 32", "endian: little\nencoding: gzip\n\n") + gz);
  const std::string message = errorReadingEverySlice(*openNrrdSource(dir / "v.nrrd"), Status::Io);
  EXPECT_TRUE(contains(message, (dir / "v.nrrd").string())) << message;
  EXPECT_TRUE(contains(message, "truncated gzip stream")) << message;
  EXPECT_TRUE(contains(message, "262144")) << message;
}

TEST(NrrdSource, ReportsGzipDataShorterThanTheHeaderSays) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, 4, pattern16);  // 4 slices, the header says 32
  writeFile(dir / "v.nrrd",
            header("ushort", "64 64 32", "endian: little\nencoding: gzip\n\n") + gzipBytes(bytesOf(volume, false)));
  const auto source = openNrrdSource(dir / "v.nrrd");
  std::vector<float> out(std::size_t(kW) * kH);
  for (int z = 0; z < 4; ++z) source->readSlice(z, out.data());
  expectError(
      [&] { source->readSlice(4, out.data()); }, Status::Io,
      {"v.nrrd", "truncated: header says 64 x 64 x 32 uint16 (262144 bytes) but the gzip data holds 32768 bytes"});
  expectError([&] { source->readSlice(5, out.data()); }, Status::Io, {"v.nrrd", "an earlier read failed"});
}

TEST(NrrdSource, ReportsCorruptGzipData) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, 2, pattern16);
  std::string gz = gzipBytes(bytesOf(volume, false));
  for (std::size_t i = 20; i < 60; ++i) gz[i] = char(0xff);
  writeFile(dir / "v.nrrd", header("ushort", "64 64 2", "endian: little\nencoding: gzip\n\n") + gz);
  const auto source = openNrrdSource(dir / "v.nrrd");
  std::vector<float> out(std::size_t(kW) * kH);
  expectError(
      [&] {
        source->readSlice(0, out.data());
        source->readSlice(1, out.data());
      },
      Status::Io, {"v.nrrd", "corrupt gzip data"});
}

TEST(NrrdSource, RejectsUnknownEncodings) {
  TempDir dir;
  writeFile(dir / "v.nrrd", header("uchar", "2 2 2", "encoding: bzip2\n\n") + "BZh9");
  expectError([&] { openNrrdSource(dir / "v.nrrd"); }, Status::InvalidInput,
              {"v.nrrd", "line 7", "unknown encoding 'bzip2' (unfurl reads raw, gzip, ascii)"});
}

TEST(NrrdSource, RejectsAbsurdSizesBeforeReadingAnything) {
  TempDir dir;
  const auto start = std::chrono::steady_clock::now();
  writeFile(dir / "a.nrrd", header("ushort", "1000000 1000000 1000000", "endian: little\nencoding: raw\n\n") + "xx");
  expectError([&] { openNrrdSource(dir / "a.nrrd"); }, Status::InvalidInput,
              {"a.nrrd", "1000000 x 1000000 x 1000000", "2^40"});
  writeFile(dir / "b.nrrd", header("ushort", "2000000000 2000000000 2000000000", "endian: little\nencoding: raw\n\n"));
  expectError([&] { openNrrdSource(dir / "b.nrrd"); }, Status::InvalidInput, {"b.nrrd", "overflows"});
  writeFile(dir / "c.nrrd", header("ushort", "1000000 1000000 1", "endian: little\nencoding: raw\n\n"));
  expectError([&] { openNrrdSource(dir / "c.nrrd"); }, Status::InvalidInput, {"c.nrrd", "per slice"});
  // 10^12 voxels is within 2^40, but the data cannot hold them: raw fails on the file size, gzip on
  // deflate's maximal compression ratio, both before any slice is read.
  writeFile(dir / "d.nrrd", header("uchar", "10000 10000 10000", "encoding: raw\n\n") + std::string(1000, 'x'));
  expectError([&] { openNrrdSource(dir / "d.nrrd"); }, Status::Io, {"d.nrrd", "truncated", "1000000000000 bytes"});
  writeFile(dir / "e.nrrd",
            header("uchar", "10000 10000 10000", "encoding: gzip\n\n") + gzipBytes(std::string(100000, '\0')));
  expectError([&] { openNrrdSource(dir / "e.nrrd"); }, Status::Io, {"e.nrrd", "truncated", "compressed bytes"});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 2.0);
}

TEST(NrrdSource, RejectsAMissingDataFile) {
  TempDir dir;
  writeFile(dir / "v.nhdr", header("uchar", "2 2 2", "encoding: raw\ndata file: gone.raw\n"));
  expectError([&] { openNrrdSource(dir / "v.nhdr"); }, Status::Io,
              {(dir / "gone.raw").string(), "no such file", "v.nhdr"});
  writeFile(dir / "w.nhdr", header("uchar", "2 2 2", "encoding: raw\n"));
  expectError([&] { openNrrdSource(dir / "w.nhdr"); }, Status::InvalidInput, {"w.nhdr", "no data"});
  expectError([&] { openNrrdSource(dir / "absent.nrrd"); }, Status::Io, {"absent.nrrd", "no such file"});
}

TEST(NrrdSource, RejectsSeveralDataFiles) {
  TempDir dir;
  writeFile(dir / "v.nhdr", header("uchar", "2 2 2", "encoding: raw\ndata file: LIST\na.raw\nb.raw\n"));
  expectError([&] { openNrrdSource(dir / "v.nhdr"); }, Status::InvalidInput, {"v.nhdr", "several files"});
  writeFile(dir / "w.nhdr", header("uchar", "2 2 2", "encoding: raw\ndata file: slice%03d.raw 0 1 1 2\n"));
  expectError([&] { openNrrdSource(dir / "w.nhdr"); }, Status::InvalidInput, {"w.nhdr", "several files"});
}

TEST(NrrdSource, RejectsMalformedHeaders) {
  TempDir dir;
  const auto check = [&](const std::string& text, std::initializer_list<std::string> parts,
                         Status status = Status::InvalidInput) {
    writeFile(dir / "m.nrrd", text);
    expectError([&] { openNrrdSource(dir / "m.nrrd"); }, status, parts);
  };
  // A NUL would cut the data file's name (and messages) short.
  std::string nul = "encoding: raw\ndata file: v.raw?.txt\n";
  nul[nul.find('?')] = '\0';
  check(header("uchar", "2 2 2", nul), {"m.nrrd", "NUL byte in a header line"});
  std::string data(17, '\0');  // a blank line, then 16 bytes (written so to avoid GCC 12's -Wrestrict)
  data[0] = '\n';
  check("PNG\nfoo\n", {"m.nrrd", "not a NRRD file", "NRRD0001 to NRRD0005"});
  check("NRRD0009\n", {"not a NRRD file"});
  check(header("ushort", "2 2 2", "encoding: raw\n") + data, {"m.nrrd", "no \"endian\" field", "uint16"});
  check(header("ushort", "2 2 2", "endian: middle\nencoding: raw\n") + data, {"endian", "middle"});
  check(header("long long", "2 2 2", "endian: little\nencoding: raw\n") + data, {"line 4", "int64", "not supported"});
  check(header("complex", "2 2 2", "encoding: raw\n") + data, {"line 4", "unknown type"});
  check(header("uchar", "2 2", "encoding: raw\n") + data, {"line 6", "sizes has 2 entries"});
  check(header("uchar", "2 -2 2", "encoding: raw\n") + data, {"line 6", "not a positive integer"});
  check(header("uchar", "2 0 2", "encoding: raw\n") + data, {"every size must be at least 1"});
  check("NRRD0004\ntype: uchar\ndimension: 2\nsizes: 4 4\nencoding: raw\n" + data, {"line 3", "dimension 2; need 3"});
  check("NRRD0004\ntype: uchar\nsizes: 4 4 4\nencoding: raw\n" + data, {"no \"dimension\" field"});
  check(header("uchar", "2 2 2", "") + data, {"no \"encoding\" field"});
  check(header("uchar", "2 2 2", "encoding: gzip\nbyte skip: -1\n") + data, {"byte skip -1", "raw"});
  check(header("uchar", "2 2 2", "encoding: raw\nencoding: raw\n") + data, {"line 8", "given twice", "line 7"});
  check(header("uchar", "2 2 2", "encoding: raw\nthis is not a field\n") + data, {"line 8", "name: value"});
  check(header("uchar", "2 2 2", "encoding: raw\nspacings: 1 x 1\n") + data, {"line 8", "spacings", "not a number"});
  check(header("uchar", "2 2 2", "encoding: raw\nline skip: 5\n") + data, {"line skip 5"}, Status::Io);
}

TEST(NrrdSource, ReportsAsciiDataWithTooFewOrBadNumbers) {
  TempDir dir;
  writeFile(dir / "v.nrrd", header("float", "2 2 2", "encoding: text\n\n1.5 2.5 3.5 4.5 5.5 6.5 7.5     "));
  const auto source = openNrrdSource(dir / "v.nrrd");
  std::vector<float> out(4);
  source->readSlice(0, out.data());
  EXPECT_EQ(out[3], 4.5f);
  expectError([&] { source->readSlice(1, out.data()); }, Status::Io, {"v.nrrd", "truncated", "holds 7"});
  writeFile(dir / "w.nrrd", header("uchar", "2 2 2", "encoding: ascii\n\n1 2 3 4\n5 6 7 300\n"));
  const auto bytes = openNrrdSource(dir / "w.nrrd");
  bytes->readSlice(0, out.data());
  expectError([&] { bytes->readSlice(1, out.data()); }, Status::InvalidInput,
              {"w.nrrd", "sample 7", "300", "not a uint8"});
}

}  // namespace
